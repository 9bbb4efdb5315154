"""A scene holds exactly the fields and history its formulation and material declare."""

import pytest

from gpfem_fenicsx.case import load_case
from gpfem_fenicsx.formulations import get_formulation
from gpfem_fenicsx.materials import bind
from gpfem_fenicsx.scene import CONSTITUTIVE_FIELDS
from gpfem_fenicsx.simulation import build_problem


@pytest.mark.parametrize(
    "name", ["verification/hencky_compression", "verification/thick_cylinder_lame"]
)
def test_scene_allocates_only_what_is_declared(name):
    case = load_case(name).case
    scene, _, bridge = build_problem(case)
    req = get_formulation(case.formulation).requirements
    material = bind(case.material)
    assert set(scene.parts) == {f.name for f in req.unknowns}
    assert set(scene.spaces) == {f.name for f in req.unknowns}
    assert set(scene.quadrature) == {name for name, _ in CONSTITUTIVE_FIELDS}
    expected = {h.name: h.size for h in material.history} | {
        h.name: h.size for h in req.kinematic_history
    }
    assert {k: v.shape[1] for k, v in scene.history.items()} == expected
    assert scene.material_history.shape == (scene.num_gauss_points, material.history_size)
    # history lives in quadrature Functions: material block + each kinematic variable
    assert set(scene.history_functions) == {"material_history"} | {
        h.name for h in req.kinematic_history
    }
    assert scene.history_functions["material_history"].x.array.size == scene.material_history.size
    assert set(scene.pressures) == {p.boundary for p in case.loading.pressure}
    assert (scene.radius is not None) == (case.analysis == "axisymmetric")
    # one Gauss point per P1 triangle, stress and tangent sized accordingly
    assert scene.num_gauss_points == scene.num_cells
    assert scene.quadrature["tangent"].x.array.size == 20 * scene.num_gauss_points
    assert bridge.update()


@pytest.mark.parametrize(
    "form, fields, kinematic",
    [
        ("u", {"displacement"}, {"volume_ratio"}),
        ("u-p", {"displacement", "mean_stress"}, {"volume_ratio"}),
        ("u-J", {"displacement", "dilatation"}, {"volume_ratio", "mixed_volume_ratio"}),
        ("u-J-p", {"displacement", "dilatation", "mean_stress"},
         {"volume_ratio", "mixed_volume_ratio"}),
    ],
)  # fmt: skip
def test_mixed_scene_allocates_only_its_fields(form, fields, kinematic):
    """Each formulation gets exactly its unknowns and kinematic history; dof maps partition
    the mixed solution vector."""
    import numpy as np

    case = load_case("verification/cook", [f"formulation={form}", "mesh.divisions=4"]).case
    scene, _, bridge = build_problem(case)
    assert set(scene.parts) == fields and set(scene.spaces) == fields
    assert set(scene.history) - {"elastic_left_cauchy_green"} == kinematic
    joined = np.concatenate([scene.dof_maps[name] for name in fields])
    assert np.array_equal(np.sort(joined), np.arange(scene.solution.x.array.size))
    assert bridge.update()


def test_dirichlet_region_releases_particles_that_leave_it():
    """The smooth prescribed footing holds u_y only at the footing-base particles under the
    footing (x <= B/2) and on its base at the step's start: moving the edge particles past the
    edge releases them from the DirichletBC (and the convergence blocks); back under the
    footing but above its base they stay free; back on the base they are held again."""
    import numpy as np

    case = load_case("strip_footing", ["parameters.footing=prescribed_smooth"]).case
    scene, _, _ = build_problem(case)
    vertical = [d for d in scene.dirichlet if d.region is not None]
    assert len(vertical) == 1 and vertical[0].component == 1
    d = vertical[0]
    x = scene.mesh.geometry.x
    under = x[d.nodes, 0]
    assert d.active.all() and under.max() == pytest.approx(0.5)

    def held_y_dofs():
        bc = scene.bcs[scene._bc_slot[1]]
        return set(np.asarray(bc.dof_indices()[0]).tolist())

    before = held_y_dofs()
    edge = np.flatnonzero(under > 0.5 - 1e-9)
    # every call evaluates the region at the start of the step, t = 0: the base at y = 5 B
    x[d.nodes[edge], 0] += 0.01
    assert scene.set_load_step(0.0, 0.01)
    assert not d.active[edge].any() and d.active.sum() == d.dofs.size - edge.size
    after = held_y_dofs()
    assert after < before and len(before - after) == edge.size
    assert not scene.set_load_step(0.0, 0.01)  # nothing moved: no rebuild
    # back under the footing but risen beside it: not pinned again above the base
    x[d.nodes[edge], 0] -= 0.01
    x[d.nodes[edge], 1] += 0.02
    assert not scene.set_load_step(0.0, 0.01) and not d.active[edge].any()
    # back on the base: held again
    x[d.nodes[edge], 1] -= 0.02
    assert scene.set_load_step(0.0, 0.01) and held_y_dofs() == before
