"""The smoothed contact outline (log-sum-exp of the face distances, ``smoothing`` > 0)."""

import math

import numpy as np
import pytest

from gpfem_fenicsx.case import CaseError
from gpfem_fenicsx.case.schema import ContactSpec, RigidBodySpec
from gpfem_fenicsx.contact import ConvexPart, RigidBody

SQUARE = ConvexPart(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))
DELTA = 0.01


def test_faces_are_kept_and_corners_cut_by_delta_log_2():
    """Mid-face the depth is the polygon's to round-off (the other faces are 50 delta away);
    on a corner's bisector the two faces' distances s are equal and phi = s + delta log 2, so
    the corner is outside (-phi = -delta log 2) and the surface crosses the bisector where
    s = -delta log 2, with the normal the mean of the two faces' normals."""
    body = RigidBody("b", (SQUARE,), DELTA)
    depth, normal = body.penetration(np.array([[0.5, 0.999], [0.5, 0.5]]), (0.0, 0.0))
    assert depth[0] == pytest.approx(1e-3, rel=1e-12)
    assert np.allclose(normal[0], [0.0, 1.0], atol=1e-12)
    assert depth[1] == pytest.approx(0.5 - DELTA * math.log(4), rel=1e-12)  # four equal faces
    corner = np.array([[1.0, 1.0], [1.0 - DELTA * math.log(2), 1.0 - DELTA * math.log(2)]])
    signed, grad = body.smooth_state(corner, (0.0, 0.0))
    assert signed[0] == pytest.approx(-DELTA * math.log(2), rel=1e-9)
    assert signed[1] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(grad[1], [0.5, 0.5], atol=1e-12)  # the mean of the two face normals


def test_gradient_is_the_derivative_of_phi():
    """Central differences (h = 1e-7) of -phi near a corner match -grad phi to 1e-7."""
    body = RigidBody("b", (SQUARE,), DELTA)
    x = np.array([[0.995, 0.99]])
    _, grad = body.smooth_state(x, (0.0, 0.0))
    h = 1e-7
    for k in range(2):
        e = np.zeros((1, 2))
        e[0, k] = h
        (sp,), _ = body.smooth_state(x + e, (0.0, 0.0))
        (sm,), _ = body.smooth_state(x - e, (0.0, 0.0))
        assert -(sp - sm) / (2 * h) == pytest.approx(grad[0, k], abs=1e-7)


def test_entry_plane_is_the_tangent_plane_at_the_step_start():
    """The plane's depth at the step-start point is -phi / |grad phi| and grows at rate 1
    along -n, with n = grad phi / |grad phi| (the linearised smoothed outline); the body's
    offset moves the plane with it.  With smoothing 0 the plane is the entry face."""
    body = RigidBody("b", (SQUARE,), DELTA)
    y0 = np.array([[0.995, 0.99], [0.5, 0.999]])
    ((n, v),) = body.entry_planes(y0, (0.0, 0.0))
    signed, grad = body.smooth_state(y0, (0.0, 0.0))
    length = np.linalg.norm(grad, axis=1)
    assert np.allclose(n, grad / length[:, None], rtol=1e-14)
    offset = np.array([0.001, -0.002])
    depth, normal = body.penetration(y0 + offset, offset, [(n, v)])
    assert np.allclose(depth, signed / length, rtol=1e-12) and np.allclose(normal, n)
    step = 1e-4 * n
    deeper, _ = body.penetration(y0 + offset - step, offset, [(n, v)])
    assert np.allclose(deeper - depth, 1e-4, rtol=1e-9)
    ((face_n, face_v),) = RigidBody("b", (SQUARE,)).entry_planes(y0, (0.0, 0.0))
    assert np.allclose(face_n, [[1, 0], [0, 1]]) and np.allclose(face_v, [[1, 0], [1, 1]])


def test_normal_turns_continuously_round_a_corner():
    """A point moving at depth 2 delta under the top face to the corner's bisector: the
    normal turns monotonically from (0, 1) to 45 degrees, less than 3 degrees per step of
    delta / 20, where the closest-face normal jumps by 90 degrees on the bisector."""
    body = RigidBody("b", (SQUARE,), DELTA)
    x = np.linspace(1 - 12 * DELTA, 1 - 2 * DELTA, 201)
    path = np.column_stack([x, np.full_like(x, 1 - 2 * DELTA)])
    _, normal = body.penetration(path, (0.0, 0.0))
    angle = np.degrees(np.arctan2(normal[:, 0], normal[:, 1]))
    assert angle[0] == pytest.approx(0.0, abs=0.01) and angle[-1] == pytest.approx(45, abs=1e-9)
    assert np.all(np.diff(angle) > 0) and np.max(np.diff(angle)) < 3.0
    _, closest = RigidBody("b", (SQUARE,)).penetration(
        path + np.array([DELTA / 4, 0.0]), (0.0, 0.0)
    )
    assert np.ptp(closest[:, 0]) == 1.0  # the polygon's normal jumps from (0, 1) to (1, 0)


def test_points_move_on_to_the_smoothed_outline():
    """Polygon vertices and mid-face points moved on to phi = 0 (to 1e-12 delta): a corner
    moves in along its bisector by delta log 2 sqrt(2) (the 90 degree corner's cut); a
    mid-face point stays where it is."""
    body = RigidBody("b", (SQUARE,), DELTA)
    offset = np.array([0.3, -0.2])
    points = np.array([[1.0, 1.0], [0.5, 1.0], [0.0, 0.0]]) + offset
    moved = body.onto_outline(points, offset)
    signed, _ = body.smooth_state(moved, offset)
    assert np.all(np.abs(signed) < 1e-12 * DELTA)
    corner_cut = DELTA * math.log(2) * math.sqrt(2)
    assert np.hypot(*(moved[0] - points[0])) == pytest.approx(corner_cut, rel=1e-3)
    assert np.allclose(moved[1], points[1], atol=1e-15)
    assert np.array_equal(RigidBody("b", (SQUARE,)).onto_outline(points, offset), points)


def test_smoothing_must_be_a_non_negative_length():
    body = RigidBodySpec("p", ((0, 0, 1, 0, 1, 1),), smoothing=-1e-3)
    with pytest.raises(CaseError, match=r"contact\.bodies\.0\.smoothing"):
        ContactSpec(bodies=(body,)).validate()


def test_smoothed_punch_matches_the_sharp_one(tmp_path):
    """The coarse contact punch with its outline smoothed over 0.001 B: the Prandtl load is
    the sharp punch's within 1 %, and the growing active set reaches the same load as the
    per-iterate one (1e-6), as without smoothing.  The edge node lies 0.0094 B inside the
    corner, 9.4 delta: with delta = 0.01 B the cut corner (phi = 3.3e-3 B there) frees it and
    the load falls by 22 %, so the smoothing must stay well below the particles' distance
    from a corner that should carry load."""
    from tests.contact.test_rigid_contact import _q

    sharp = _q("rigid_punch", tmp_path, "loading.steps=6")
    smooth = _q("rigid_punch", tmp_path, "loading.steps=6", "contact.bodies.0.smoothing=0.001")
    grown = _q("rigid_punch", tmp_path, "loading.steps=6", "contact.bodies.0.smoothing=0.001",
               "contact.active_set=growing")  # fmt: skip
    assert smooth == pytest.approx(sharp, rel=0.01)
    assert grown == pytest.approx(smooth, rel=1e-6)
    assert smooth != sharp  # the smoothing reached the contact
