"""Rigid bodies and nodal penalty contact."""

import json
import math

import numpy as np
import pytest

from gpfem_fenicsx.case import CaseError
from gpfem_fenicsx.case.schema import ContactSpec, RigidBodySpec
from gpfem_fenicsx.contact import ConvexPart, RigidBody, contact_forces, contact_stiffness
from tests.conftest import gpfem, run_case


def test_penetration_depth_and_normal():
    """Unit square: depth to the nearest face and that face's outward normal."""
    body = RigidBody("b", (ConvexPart(np.array([[0, 0], [1, 0], [1, 1], [0, 1]])),))
    pts = np.array([[0.5, 0.9], [0.05, 0.5], [0.5, 0.2], [2.0, 2.0], [0.5, 1.0]])
    depth, normal = body.penetration(pts, offset=(0.0, 0.0))
    assert np.allclose(depth, [0.1, 0.05, 0.2, 0.0, 0.0])
    assert np.allclose(normal[:3], [[0, 1], [-1, 0], [0, -1]])
    moved, _ = body.penetration(pts, offset=(0.0, -0.5))  # body moved down by 0.5
    assert np.allclose(moved[:3], [0.0, 0.0, 0.3])  # now y in [-0.5, 0.5]


def test_union_takes_the_deepest_part():
    a = ConvexPart(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]))
    b = ConvexPart(np.array([[0.5, 0], [2, 0], [2, 1], [0.5, 1]]))
    depth, _ = RigidBody("u", (a, b)).penetration(np.array([[0.9, 0.5]]), (0, 0))
    assert depth[0] == pytest.approx(0.4)  # 0.1 in a, 0.4 in b


def test_penalty_force_and_exact_stiffness():
    """F = eps A d n; the block eps A n n is the exact derivative of -F (FD check)."""
    part = ConvexPart(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]))
    x = np.array([[0.3, 0.95]])
    eps, area = np.array([1e3]), np.array([0.2])

    def residual(p):
        d, n = part.penetration(p, np.zeros(2))
        return -contact_forces(d, n, area, eps)[0]

    d, n = part.penetration(x, np.zeros(2))
    K = contact_stiffness(d, n, area, eps)[0]
    for k in range(2):
        e = np.zeros((1, 2))
        e[0, k] = 1e-6
        assert np.allclose((residual(x + e) - residual(x - e)) / 2e-6, K[:, k], atol=1e-6)


@pytest.mark.parametrize(
    "body, key",
    [
        (RigidBodySpec("p", ((0, 0, 1, 0, 0.5),)), "contact.bodies.0.parts.0"),
        (RigidBodySpec("p", ((0, 0, 0, 1, 1, 1, 1, 0),)), "contact.bodies.0.parts.0"),  # cw
        (RigidBodySpec("p", ((0, 0, 1, 0, 1, 1),), friction="sticky"),
         "contact.bodies.0.friction"),
        (RigidBodySpec("p", ((0, 0, 1, 0, 1, 1),), friction_angle=95.0),
         "contact.bodies.0.friction_angle"),
        (RigidBodySpec("1p", ((0, 0, 1, 0, 1, 1),)), "contact.bodies.0.name"),
    ],
)  # fmt: skip
def test_bad_bodies_name_the_key(body, key):
    with pytest.raises(CaseError) as err:
        ContactSpec(bodies=(body,)).validate()
    assert err.value.key == key


COARSE = ["mesh.size_near=0.125", "mesh.size=1.0"]


def _q(name, tmp_path, *sets):
    result = run_case(f"verification/{name}", tmp_path / "_".join([name, *sets]),
                      [*COARSE, *sets])  # fmt: skip
    assert result.exit_code == 0
    return result.summary["reference"]["computed"]


def test_punch_converges_to_the_prescribed_footing_as_one_over_penalty(tmp_path):
    """Contact-driven Prandtl load vs penalty 10, 100, 1000, 1e4: the deviation from the
    1e4 value falls 10x per decade (O(1/eps_N)); the limit is the prescribed-displacement
    footing of the same mesh to 2e-5 (1.3e-5 measured: the contact is unilateral)."""
    values = [_q("rigid_punch", tmp_path, f"contact.penalty={p}") for p in (10, 100, 1000, 1e4)]
    dev = [abs(v - values[-1]) for v in values[:-1]]
    assert 7 < dev[0] / dev[1] < 14 and 7 < dev[1] / dev[2] < 14, dev
    dirichlet = _q("prandtl", tmp_path)
    assert abs(values[-1] - dirichlet) / dirichlet < 2e-5
    assert abs(values[-1] - (2 + math.pi)) / (2 + math.pi) < 0.15  # coarse mesh, 5.84


def test_no_contact_terms_without_a_body(tmp_path):
    """A case without bodies never builds the contact object (prandtl: no reaction_punch)."""
    result = run_case("verification/prandtl", tmp_path, [*COARSE, "loading.steps=2"])
    assert not any(k.startswith("reaction_punch") for k in result.history[-1])


@pytest.mark.mpi
def test_punch_two_ranks_match_serial(tmp_path):
    sets = [a for s in COARSE for a in ("--set", s)]
    for np_ in (1, 2):
        res = gpfem("run", "verification/rigid_punch", "--out", str(tmp_path / str(np_)), *sets,
                    np=np_)  # fmt: skip
        assert res.returncode == 0, res.stderr
    s1, s2 = (json.loads((tmp_path / str(k) / "summary.json").read_text()) for k in (1, 2))
    a, b = s1["reference"]["computed"], s2["reference"]["computed"]
    assert abs(a - b) <= 1e-6 * abs(a), (a, b)


def test_sliding_block_coulomb_friction_is_exact(tmp_path):
    """Full slip: friction = tan(20 deg) x the normal force on the plane, to round-off; the
    normal force equals p W to the block's lateral strain (1e-3)."""
    result = run_case("verification/sliding_block", tmp_path)
    assert result.exit_code == 0
    assert result.summary["reference"]["relative_error"] < 1e-12
    last = result.history[-1]
    assert abs(last["reaction_plane_y"]) == pytest.approx(1.0e4, rel=1e-3)
    # the pushed side carries the friction force (equilibrium)
    assert last["reaction_left_x"] == pytest.approx(-last["reaction_plane_x"], rel=0.05)


def test_sliding_block_adhesion_limit(tmp_path):
    """Adhesion |t| <= alpha Su: full-slip force alpha Su L, L the current contact length
    (W times 1 + 2.6e-3 lateral strain under p = 1e5): within 5e-3 of alpha Su W."""
    sets = ["material.model=tresca", "material.Su=2e5", "contact.bodies.0.friction=adhesion",
            "contact.bodies.0.adhesion_factor=0.05", "parameters.pressure=1e5"]  # fmt: skip
    result = run_case("verification/sliding_block", tmp_path, sets)
    assert result.exit_code == 0
    assert result.summary["reference"]["relative_error"] < 5e-3
    assert result.summary["reference"]["computed"] > 1e4  # longer, not shorter, contact


def test_interface_tractions_balance_the_body_force_while_the_block_sticks(tmp_path):
    """Below the slip limit (slide 1e-8 m in one step: the nodes stick, t = -eps_T s) the
    final interface output's tangential stresses, times each particle's tributary length on
    the flat plane (exact for P1), sum to the plane's horizontal force in history.csv.  The
    output is read from the step's contact report: evaluating the contact again after the
    step's commit counted the step's slip twice (2253 against 1483 N/m)."""
    from gpfem_fenicsx.output.snapshot import StateSnapshot

    result = run_case("verification/sliding_block", tmp_path,
                      ["parameters.slide=1e-8", "loading.steps=1"])  # fmt: skip
    assert result.exit_code == 0
    snapshot = StateSnapshot.load(tmp_path / "final_state.npz")
    plane = snapshot.interfaces["plane"]
    order = np.argsort(plane["x"])
    x, t, normal = (plane[k][order] for k in ("x", "tangential_stress", "normal_stress"))
    limit = math.tan(math.radians(20.0)) * normal
    assert x.size == 9 and np.all(np.abs(t[:-1]) < 0.9 * limit[:-1])  # all but the far corner
    edges = np.diff(x)
    tributary = 0.5 * (np.r_[edges, 0.0] + np.r_[0.0, edges])
    force = result.history[-1]["reaction_plane_x"]
    # the soil's tangential stress is along tau = (-n_y, n_x) = (-1, 0) (n = (0, 1), the
    # plane's normal): the force on the soil is -sum L t.  Tolerance: the tributary lengths of
    # the current positions against the step-start areas (one step's strain, 3e-5 here)
    assert float(np.sum(-tributary * t)) == pytest.approx(force, rel=2e-4)


def test_adhesion_needs_a_strength():
    from gpfem_fenicsx.case import load_case

    with pytest.raises(CaseError) as err:
        load_case("verification/sliding_block", ["contact.bodies.0.friction=adhesion"])
    assert err.value.key == "contact.bodies.0.friction"


def test_tool_shapes_are_valid_convex_bodies():
    """Cone (60 deg, 10 cm2), tube with a 20 deg tapered round shoe, piston: penetration of
    probe points matches the geometry."""
    from gpfem_fenicsx.contact import shapes

    R = 0.01784
    cone = RigidBody("cone", tuple(ConvexPart(np.reshape(p, (-1, 2)))
                                   for p in shapes.cone(R, 60.0, 0.2, tip_y=0.0)))  # fmt: skip
    shoulder = R / math.tan(math.radians(30))
    d, n = cone.penetration(np.array([[0.0, 0.001], [R - 1e-4, shoulder + 0.05], [2 * R, 0.1]]),
                            (0, 0))  # fmt: skip
    assert d[0] > 0 and d[2] == 0
    assert d[1] == pytest.approx(1e-4) and np.allclose(n[1], [1, 0])
    wall = shapes.tube(0.05, 0.005, 20.0, 0.001, 0.3, tip_y=0.0)
    tube = RigidBody("tube", tuple(ConvexPart(np.reshape(p, (-1, 2))) for p in wall))
    d, n = tube.penetration(np.array([[0.051, 0.0002], [0.0525, 0.2]]), (0, 0))
    assert d[0] > 0 and np.allclose(n[0], [0, -1], atol=0.3)  # at the round tip: downwards
    assert d[1] == pytest.approx(0.0025)  # mid-wall: half the thickness to either face
    piston = shapes.piston(0.049, 0.1, 0.05)
    assert len(piston) == 1 and len(piston[0]) == 8
    with pytest.raises(ValueError):
        shapes.tube(0.05, 0.005, 20.0, 0.01, 0.3, tip_y=0.0)  # tip radius > thickness


@pytest.mark.slow
@pytest.mark.parametrize("friction", ["frictionless", "adhesion"])
def test_stiff_soil_footing_reaches_prandtl_with_contact(friction, tmp_path):
    """E/Su = 1e4, h = B/64 near the edge, u-J-p: smooth and rough (adhesion, alpha = 1)
    contact footings within 3 % of 2 + pi (u-J: 2.97 % smooth, 3.02 % rough; the smooth one
    equals the prescribed-displacement footing of the same mesh, 5.2941)."""
    sets = ["formulation=u-J-p", "mesh.size_near=0.015625", "mesh.size=0.125",
            f"contact.bodies.0.friction={friction}",
            "contact.bodies.0.adhesion_factor=1.0"]  # fmt: skip
    result = run_case("verification/rigid_punch", tmp_path, sets)
    assert result.exit_code == 0
    assert result.summary["reference"]["relative_error"] < 0.03


def test_cone_with_a_rounded_shoulder():
    """The rounded shoulder (and apex) are tangent to the faces and lie inside the sharp cone."""
    from gpfem_fenicsx.contact import shapes

    R, r = 0.01784, 0.01784 / 4
    sharp = RigidBody("c", (ConvexPart(np.reshape(shapes.cone(R, 60.0, 0.2, 0.0)[0], (-1, 2))),))
    pts = np.reshape(shapes.cone(R, 60.0, 0.2, 0.0, shoulder_radius=r)[0], (-1, 2))
    ConvexPart(pts)  # convex, counter-clockwise
    face = pts[1]
    assert face[0] / face[1] == pytest.approx(np.tan(np.radians(30.0)), rel=1e-12)
    assert pts[5][0] == pytest.approx(R)  # the arc ends on the shaft
    arc = pts[1:6]
    centre = np.array([R - r, arc[-1][1]])
    assert np.allclose(np.hypot(*(arc - centre).T), r, rtol=1e-12)
    inside = sharp.penetration(0.999 * pts[1:6] + 0.001 * np.array([0.0, 0.1]), (0.0, 0.0))[0]
    assert np.all(inside > 0)
    with pytest.raises(ValueError):
        shapes.cone(R, 60.0, 0.2, 0.0, shoulder_radius=R)
    # rounded apex: the faces are kept, the lowest point rises by r (1 / sin 30 - 1) = r
    tip = np.reshape(shapes.cone(R, 60.0, 0.2, 0.0, tip_radius=r)[0], (-1, 2))
    ConvexPart(tip)
    assert tip[:, 1].min() == pytest.approx(r, rel=1e-12)
    assert tip[0].tolist() == pytest.approx([0.0, r])
    tangent = tip[4]
    assert tangent[0] / tangent[1] == pytest.approx(np.tan(np.radians(30.0)), rel=1e-12)
    with pytest.raises(ValueError):
        shapes.cone(R, 60.0, 0.2, 0.0, tip_radius=R / 2)


def test_coulomb_limit_is_on_the_effective_normal_stress():
    """Sliding: |t| = mu max(eps_N d - pw, 0); dt/dpw and dt/dd match finite differences."""
    from gpfem_fenicsx.contact.penalty import COULOMB, tangential_update

    eps_n, eps_t, mu = 1e6, 1e5, 0.4
    depth = np.array([2e-4, 2e-4, 1e-4])
    pw = np.array([50.0, 150.0, 120.0])  # the last exceeds the contact stress: no friction
    slip = np.array([1e-2, -1e-2, 1e-2])  # far beyond the stick range
    args = (COULOMB, np.zeros(3), slip)
    t, _, _, dt_dd, dt_dpw = tangential_update(*args, depth, eps_n, eps_t, mu, 0.0, pw)
    expected = mu * np.maximum(eps_n * depth - pw, 0.0) * -np.sign(slip)
    np.testing.assert_allclose(t, expected, rtol=1e-14)
    assert t[2] == 0.0
    h = 1e-3
    t_p = tangential_update(*args, depth, eps_n, eps_t, mu, 0.0, pw + h)[0]
    np.testing.assert_allclose(dt_dpw[:2], ((t_p - t) / h)[:2], rtol=1e-6)
    t_d = tangential_update(*args, depth + 1e-9, eps_n, eps_t, mu, 0.0, pw)[0]
    np.testing.assert_allclose(dt_dd[:2], ((t_d - t) / 1e-9)[:2], rtol=1e-5)
    total = tangential_update(*args, depth, eps_n, eps_t, mu, 0.0)[0]  # total stress
    np.testing.assert_allclose(total, mu * eps_n * depth * -np.sign(slip), rtol=1e-14)


@pytest.mark.parametrize("mode", ["fixed", "growing"])
def test_fixed_active_set_reaches_the_same_contact_solution(tmp_path, mode):
    """``contact.active_set = fixed`` (set held within a solve, corrected between solves) and
    ``growing`` (nodes join at any iterate) converge to the same punch load as the
    per-iterate active set (1e-6)."""
    newton = _q("rigid_punch", tmp_path, "loading.steps=6")
    held = _q("rigid_punch", tmp_path, "loading.steps=6", f"contact.active_set={mode}")
    assert held == pytest.approx(newton, rel=1e-6)
