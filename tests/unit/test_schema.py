import tomllib

import pytest

from gpfem_fenicsx.case import CaseError, from_dict, load_case, to_dict
from gpfem_fenicsx.case.schema import FORMULATION_NAMES, MATERIALS
from gpfem_fenicsx.case.toml_io import dumps


def _case(overrides=()):
    return load_case("verification/hencky_compression", list(overrides)).case


def test_round_trip_through_dict_and_toml():
    case = _case()
    assert from_dict(to_dict(case)) == case
    assert from_dict(tomllib.loads(dumps(to_dict(case)))) == case


@pytest.mark.parametrize(
    ("override", "path", "expected"),
    [
        ("material.E=2.5e4", ("material", "E"), 2.5e4),
        ("material.nu=0.45", ("material", "nu"), 0.45),
        ("mesh.size=0.125", ("mesh", "size"), 0.125),
        ("loading.steps=7", ("loading", "steps"), 7),
        ("geometry.width=2", ("geometry", "width"), 2.0),
        ("formulation=u", ("formulation",), "u"),
        ("material.model=hencky", ("material", "model"), "hencky"),
        ("parameters.stretch=0.7", ("parameters",), {"stretch": 0.7}),
        ("loading.dirichlet.2.value=-0.1*t", ("loading", "dirichlet"), None),
        ("output.reactions=top,bottom", ("output", "reactions"), ("top", "bottom")),
    ],
)
def test_overrides_are_typed(override, path, expected):
    case = _case([override])
    value = case
    for part in path:
        value = value.get(part) if isinstance(value, dict) else getattr(value, part, None)
        if part == "model":
            value = type(case.material).model
    if expected is None:
        assert case.loading.dirichlet[2].value == "-0.1*t"
    else:
        assert value == expected


@pytest.mark.parametrize(
    ("override", "key", "reason"),
    [
        ("material.E=0", "material.E", "must be > 0"),
        ("material.E=-3", "material.E", "must be > 0"),
        ("material.E=abc", "material.E", "expected a number"),
        ("material.nu=0.5", "material.nu", "(-1, 0.5)"),
        ("material.nu=-1", "material.nu", "(-1, 0.5)"),
        ("mesh.size=-0.1", "mesh.size", "must be > 0"),
        ("mesh.size=5", "mesh.size", "larger than the geometry"),
        ("loading.steps=0", "loading.steps", "positive integer"),
        ("loading.steps=2.5", "loading.steps", "expected an integer"),
        ("geometry.width=-1", "geometry.width", "must be > 0"),
        ("formulation=u-X", "formulation", "must be one of"),
        ("material.model=rubber", "material.model", "must be one of"),
        ("material.Su=3", "material.Su", "unknown key"),
        ("mesh.colour=red", "mesh.colour", "unknown key"),
        ("nonsense.key=1", "nonsense", "unknown key"),
        ("parameters.gamma=1", "parameters.gamma", "unknown case parameter"),
        ("loading.dirichlet.9.value=0", "loading.dirichlet.9", "out of range"),
        ("loading.dirichlet.2.value=foo*t", "loading.dirichlet.2.value", "unknown name 'foo'"),
        ("loading.dirichlet.2.value=__import__('os')", "loading.dirichlet.2.value",
         "is not a function"),
        ("loading.dirichlet.2.value=(t", "loading.dirichlet.2.value", "cannot parse"),
        ("loading.dirichlet.0.boundary=middle", "loading.dirichlet.0.boundary", "must be one of"),
        ("remeshing.enabled=true", "remeshing", "needs a trigger"),
        ("remeshing.mapping=nearest", "remeshing.mapping", "must be one of"),
        ("remeshing.min_quality=1.5", "remeshing.min_quality", "[0, 1)"),
        ("remeshing.remove_fraction=1.5", "remeshing.remove_fraction", "[0, 1)"),
        ("remeshing.wrap_tolerance=-0.1", "remeshing.wrap_tolerance", "[0, 1)"),
        ("solver.linear_solver=cg", "solver.linear_solver", "must be one of"),
        ("material.E", "material.E", "key=value"),
    ],
)
def test_bad_input_names_key_and_reason(override, key, reason):
    with pytest.raises(CaseError) as err:
        _case([override])
    assert err.value.key == key
    assert reason in err.value.reason


def test_registries_match_schema():
    """Each catalogued formulation loads a class of that name, with a pore pressure exactly
    when the schema lets it take ``hydraulics``."""
    from gpfem_fenicsx.case.schema import HYDRO_FORMULATIONS
    from gpfem_fenicsx.formulations import FORMULATIONS
    from gpfem_fenicsx.materials import MODELS

    assert tuple(FORMULATIONS) == FORMULATION_NAMES
    for name, cls in FORMULATIONS.items():
        unknowns = {u.name for u in cls.requirements.unknowns}
        assert cls.name == name and ("pore_pressure" in unknowns) == (name in HYDRO_FORMULATIONS)
    assert set(MODELS) == set(MATERIALS)


def test_unknown_case_name():
    with pytest.raises(CaseError, match="no case script"):
        load_case("no_such_case")


def test_broken_script_is_bad_input(tmp_path):
    script = tmp_path / "broken.py"
    script.write_text("def case():\n    return 1 / 0\n")
    with pytest.raises(CaseError, match="ZeroDivisionError"):
        load_case(str(script))
    (tmp_path / "none.py").write_text("x = 1\n")
    with pytest.raises(CaseError, match="defines no function case"):
        load_case(str(tmp_path / "none.py"))
    (tmp_path / "bad.toml").write_text("name = \n")
    with pytest.raises(CaseError, match="not valid TOML"):
        load_case(str(tmp_path / "bad.toml"))


def test_switching_material_model_keeps_shared_parameters():
    case = _case(["material.model=tresca", "material.Su=2.5"])
    assert case.material.model == "tresca"
    assert (case.material.E, case.material.nu, case.material.Su) == (1.0e4, 0.3, 2.5)
    with pytest.raises(CaseError, match=r"material\.Su"):
        _case(["material.model=tresca", "material.Su=-1"])
    with pytest.raises(CaseError, match=r"material\.tolerance"):
        _case(["material.model=von_mises", "material.tolerance=0.5"])


def test_set_appends_a_list_entry_one_past_the_end():
    """``loading.dirichlet.<n>.*`` with n the list's length appends an entry that the next
    overrides fill; beyond that, and unknown keys of the new entry, are refused."""
    base = load_case("verification/hencky_compression").case.loading.dirichlet
    n = len(base)
    sets = [f"loading.dirichlet.{n}.boundary=left", f"loading.dirichlet.{n}.component=1",
            f"loading.dirichlet.{n}.value=0.01 * t"]  # fmt: skip
    added = load_case("verification/hencky_compression", sets).case.loading.dirichlet
    assert added[:n] == base and (added[n].boundary, added[n].component) == ("left", 1)
    assert added[n].value == "0.01 * t"
    with pytest.raises(CaseError, match=f"index {n + 1} out of range"):
        load_case("verification/hencky_compression", [f"loading.dirichlet.{n + 1}.value=0"])
    with pytest.raises(CaseError) as err:
        load_case("verification/hencky_compression", [f"loading.dirichlet.{n}.boundry=left"])
    assert err.value.key == f"loading.dirichlet.{n}.boundry"


def test_set_none_drops_a_section_or_a_list_to_its_defaults():
    from gpfem_fenicsx.case.schema import HydraulicsSpec

    cpt = load_case("cpt", ["formulation=u-J", "hydraulics=none", "material.model=tresca"])
    assert cpt.case.hydraulics == HydraulicsSpec()
    footing = load_case("strip_footing", ["contact.bodies=none", "parameters.footing=prescribed"])
    assert footing.case.contact.bodies == ()
    with pytest.raises(CaseError, match="hydraulics"):  # without the drop: one line, the key
        load_case("cpt", ["formulation=u-J", "material.model=tresca"])
