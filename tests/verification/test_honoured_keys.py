"""A verification case honours a changed physical key or refuses it (``FIXED_KEYS``).

Each script computes some quantities when it builds the case (a prescribed motion, probe
positions, the closed form it is checked against).  A ``--set`` of a key those depend on
would leave them stale and the reported error meaningless, so the script lists such keys and
the loader refuses them with one line; every other physical key must keep the reported error
within the case's tolerance.  The sweep runs every case with each physical key changed
(E, nu, strength, hardening, Cam clay constants, dimensions, hydraulic constants).
"""

import importlib.util

import pytest

from gpfem_fenicsx.case import CaseError, list_cases, load_case
from gpfem_fenicsx.case.convert import to_dict
from tests.conftest import run_case

#: the largest relative error each case may report after a change (its verification bound)
TOLERANCES = {
    "verification/cam_clay_block": 1e-4,
    "verification/cavity_expansion": 1e-4,
    "verification/cavity_in_a_plate": 1e-2,
    "verification/cavity_remesh": 0.02,
    "verification/cook": 0.05,
    "verification/disk_under_pressure": 1e-8,
    "verification/hencky_compression": 1e-8,
    "verification/hencky_simple_shear": 1e-8,
    "verification/lame_from_file": 1e-2,
    "verification/mandel": 0.01,
    "verification/plastic_block": 1e-3,
    "verification/prandtl": 0.1,
    "verification/rigid_punch": 0.1,
    "verification/sliding_block": 1e-12,
    "verification/terzaghi": 5e-3,
    "verification/thick_cylinder_lame": 1e-2,
    "verification/thick_cylinder_large": 1e-3,
}
PHYSICAL = ("material.E", "material.nu", "material.Su", "material.H", "material.G0",
            "material.M", "material.lambda_star", "material.kappa_star", "material.OCR",
            "material.pc0", "geometry.width", "geometry.height", "geometry.inner_radius",
            "geometry.outer_radius", "geometry.radius", "hydraulics.permeability",
            "hydraulics.porosity", "hydraulics.water_bulk_modulus")  # fmt: skip
HYDRO = ("u-pw", "u-J-pw", "u-p'-pw")


def changed(key: str, value: float, material) -> float:
    """The changed value: nu by 0.05, H from 0 to E / 10, anything else by 25 %."""
    if key == "material.nu":
        return value + 0.05 if value < 0.4 else value - 0.05
    if key == "material.H" and value == 0:
        return 0.1 * material.E
    return 1.25 * value


def sweep() -> list[tuple[str, str, float]]:
    """(case, key, new value) for every physical key a verification case has."""
    out = []
    for name in sorted(TOLERANCES):
        case = load_case(name).case
        data = to_dict(case)
        for key in PHYSICAL:
            section, field = key.split(".")
            if section == "hydraulics" and case.formulation not in HYDRO:
                continue  # refused for every total-stress form (a test of the schema)
            value = data.get(section, {}).get(field)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                continue
            if value == 0 and key != "material.H":
                continue
            out.append((name, key, changed(key, value, case.material)))
    return out


def fixed_keys() -> list[tuple[str, str]]:
    """(case, key) for every key a case script declares it cannot change."""
    out = []
    for name, path in list_cases().items():
        spec = importlib.util.spec_from_file_location(f"fixed_{name.replace('/', '_')}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        out += [(name, key) for key in getattr(module, "FIXED_KEYS", {})]
    return out


def test_every_verification_case_has_a_tolerance():
    names = {n for n in list_cases() if n.startswith("verification/")}
    assert names == set(TOLERANCES)


@pytest.mark.parametrize(("name", "key"), fixed_keys())
def test_a_declared_key_is_refused_with_one_line(name, key):
    """Every FIXED_KEYS entry (a section prefix such as ``geometry`` covers its keys)."""
    target = key if "." in key else f"{key}.{next(iter(to_dict(load_case(name).case)[key]))}"
    with pytest.raises(CaseError) as err:
        load_case(name, [f"{target}=1.2345"])
    assert err.value.key == target
    assert "cannot change with --set" in err.value.reason
    assert "\n" not in str(err.value)


def test_a_declared_key_is_refused_on_a_rerun_of_the_case_file(tmp_path):
    """``gpfem run DIR/case.toml --set ...`` goes through the script's declaration too."""
    result = run_case("verification/mandel", tmp_path, ["loading.schedule.1.steps=2",
                                                        "loading.schedule.2.steps=2"])  # fmt: skip
    assert result.exit_code == 0
    with pytest.raises(CaseError, match="cannot change with --set"):
        load_case(str(tmp_path / "case.toml"), ["material.nu=0.3"])


@pytest.mark.parametrize(("name", "key", "value"), [
    ("verification/hencky_compression", "material.E", 1.25e7),
    ("verification/thick_cylinder_lame", "material.nu", 0.35),
])  # fmt: skip
def test_an_honoured_key_keeps_the_error_within_tolerance(name, key, value, tmp_path):
    result = run_case(name, tmp_path, [f"{key}={value!r}"])
    assert result.exit_code == 0
    assert result.summary["reference"]["relative_error"] <= TOLERANCES[name]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "key", "value"), sweep())
def test_a_changed_physical_key_is_honoured_or_refused(name, key, value, tmp_path):
    try:
        load_case(name, [f"{key}={value!r}"])
    except CaseError as err:
        assert err.key == key and "cannot change with --set" in err.reason
        return
    result = run_case(name, tmp_path, [f"{key}={value!r}", "output.plots=false"])
    assert result.exit_code == 0, result.summary["message"]
    error = result.summary["reference"]["relative_error"]
    assert error <= TOLERANCES[name], f"{key} = {value}: relative error {error:.3g}"
