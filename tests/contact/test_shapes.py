def test_footing_with_a_rounded_edge_is_one_convex_part():
    """The rounded bottom-right edge: arc vertices at the radius from its centre, convex."""
    import math

    import numpy as np

    from gpfem_fenicsx.contact.rigid_body import ConvexPart
    from gpfem_fenicsx.contact.shapes import footing

    (flat,) = footing(1.0, 2.0, -0.5, 5.0, corner_radius=0.1, arc_points=4)
    xy = np.reshape(flat, (-1, 2))
    ConvexPart(xy)  # raises if not convex and counter-clockwise
    arc = xy[1:6]
    np.testing.assert_allclose(np.hypot(arc[:, 0] - 0.4, arc[:, 1] - 5.1), 0.1, atol=1e-14)
    assert xy.shape[0] == 8 and math.isclose(arc[-1, 0], 0.5)


def test_round_tube_ends_in_a_half_circle():
    """Round tip: lowest point at mid-wall, every arc vertex t/2 from the centre, convex."""
    import numpy as np

    from gpfem_fenicsx.contact.rigid_body import ConvexPart, RigidBody
    from gpfem_fenicsx.contact.shapes import round_tube

    (flat,) = round_tube(0.030, 0.0075, 0.2, tip_y=0.35, arc_points=8)
    xy = np.reshape(flat, (-1, 2))
    part = ConvexPart(xy)
    arc = xy[1:10]
    np.testing.assert_allclose(np.hypot(arc[:, 0] - 0.03375, arc[:, 1] - 0.35375), 0.00375,
                               atol=1e-14)  # fmt: skip
    low = xy[np.argmin(xy[:, 1])]
    np.testing.assert_allclose(low, [0.03375, 0.35], atol=1e-14)
    # a particle 1 mm inside the inner face is pushed back into the tube (normal -x)
    depth, normal = RigidBody("tube", (part,)).penetration(np.array([[0.031, 0.45]]), (0, 0))
    np.testing.assert_allclose(depth, [0.001], atol=1e-12)
    np.testing.assert_allclose(normal, [[-1.0, 0.0]], atol=1e-12)


def test_swept_path_catches_a_particle_tunnelling_through_a_thin_wall():
    """A particle that passes through the wall in one step ends outside it but is caught;
    one moving beside it, or starting inside and leaving, is not; the wall's motion counts."""
    import numpy as np

    from gpfem_fenicsx.contact.rigid_body import ConvexPart

    wall = ConvexPart(np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 1.0], [0.0, 1.0]]))
    start = np.array([[-0.005, 0.5], [-0.005, 0.5], [0.002, 0.5], [-0.005, 0.5]])
    end = np.array([[0.02, 0.5], [-0.005, 0.9], [0.02, 0.5], [-0.004, -0.2]])
    crossed = wall.swept(start, end, (0.0, 0.0), (0.0, 0.0))
    np.testing.assert_array_equal(crossed, [True, False, False, False])
    # a fixed particle the wall sweeps over: in the wall's frame it crosses it
    assert wall.swept(np.array([[0.02, 0.5]]), np.array([[0.02, 0.5]]), (0, 0), (0.03, 0))[0]
    assert not wall.swept(np.array([[0.02, 0.5]]), np.array([[0.02, 0.5]]), (0, 0), (0, 0.1))[0]
