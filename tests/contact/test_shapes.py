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
