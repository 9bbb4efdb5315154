"""Almansi strain from the particles' original positions, against homogeneous closed forms."""

import numpy as np
import pytest

from gpfem_fenicsx.output.strain import (
    almansi_strain,
    axis_profile,
    inverse_deformation_gradient,
    stretch_strain,
)


def _patch():
    """A small triangulated square [0, 1]^2 (reference positions) and its cells."""
    X = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.4, 0.6]], dtype=float)
    cells = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return X, cells


def test_homogeneous_plane_deformation_gives_the_closed_form():
    """x = F X: every cell has F^-1 exactly and e = (1 - F^-T F^-1) / 2 (tolerance 1e-12)."""
    X, cells = _patch()
    F = np.array([[1.3, 0.4], [-0.1, 0.7]])
    x = X @ F.T + np.array([0.2, -0.5])
    finv = np.linalg.inv(F)
    expected = 0.5 * (np.eye(2) - finv.T @ finv)
    e = almansi_strain(x, X, cells)
    np.testing.assert_allclose(e[:, 0], expected[0, 0], atol=1e-12)
    np.testing.assert_allclose(e[:, 1], expected[1, 1], atol=1e-12)
    np.testing.assert_allclose(e[:, 2], expected[0, 1], atol=1e-12)
    np.testing.assert_allclose(e[:, 3], 0.0, atol=1e-15)


def test_axisymmetric_hoop_strain_is_from_the_radius_ratio():
    """Uniform radial stretch r = 1.5 R: F_theta = 1.5, e_hoop = (1 - 1/1.5^2) / 2."""
    X, cells = _patch()
    X = X + np.array([1.0, 0.0])  # off the axis
    x = X * [1.5, 1.0]
    finv = inverse_deformation_gradient(x, X, cells, axisymmetric=True)
    np.testing.assert_allclose(finv[:, 2, 2], 1 / 1.5, rtol=1e-12)
    e = almansi_strain(x, X, cells, axisymmetric=True)
    np.testing.assert_allclose(e[:, 3], 0.5 * (1 - 1 / 1.5**2), rtol=1e-12)
    np.testing.assert_allclose(e[:, 0], 0.5 * (1 - 1 / 1.5**2), rtol=1e-12)


@pytest.mark.parametrize("stretch", [0.5, 0.9, 1.0, 1.2, 2.0])
def test_stretch_strain_inverts_the_almansi_component(stretch):
    """A fibre stretched by lambda: t.e.t = (1 - 1/lambda^2) / 2 gives eps_t = lambda - 1."""
    e_tt = 0.5 * (1 - 1 / stretch**2)
    assert stretch_strain(e_tt) == pytest.approx(stretch - 1, rel=1e-12, abs=1e-15)


def test_axis_profile_averages_the_cells_at_each_axis_particle():
    """All three cells touch (0, 0.5): the value there is their area-weighted mean."""
    points = np.array([[0, 0], [1, 0], [0, 0.5], [1, 1], [0, 1]], dtype=float)
    cells = np.array([[0, 1, 2], [2, 1, 3], [2, 3, 4]])
    values = np.array([1.0, 5.0, 3.0])
    y, v = axis_profile(points, cells, values)
    np.testing.assert_allclose(y, [0.0, 0.5, 1.0])
    # areas 0.25, 0.5, 0.25: (0, 0) has cell 0, (0, 1) cell 2, (0, 0.5) all three
    np.testing.assert_allclose(v, [1.0, (0.25 * 1 + 0.5 * 5 + 0.25 * 3) / 1.0, 3.0])


def test_stress_invariants_of_uniaxial_and_pure_shear_states():
    """Uniaxial sigma: p = sigma/3, sqrt(J2) = sigma/sqrt(3); pure shear tau: sqrt(J2) = tau."""
    from gpfem_fenicsx.epoch import stress_invariants

    mean, sqrt_j2 = stress_invariants(np.array([[0.0, 6.0, 0.0, 0.0], [0.0, 0.0, 2.5, 0.0]]))
    np.testing.assert_allclose(mean, [2.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(sqrt_j2, [6.0 / np.sqrt(3.0), 2.5], rtol=1e-14)
