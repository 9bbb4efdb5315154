"""Return of transferred states to the yield surface (``materials.admissible``)."""

from __future__ import annotations

import numpy as np

from gpfem_fenicsx.case.schema import CamClay, Tresca, VonMises
from gpfem_fenicsx.materials import bind
from gpfem_fenicsx.materials.elasticity import HENCKY, HOULSBY, elastic_stress
from gpfem_fenicsx.materials.yield_surfaces import yield_function


def _state(material, be, internal):
    """f / scale and the principal log strains of a (b^e, internal) row."""
    model = int(material.parameters[0])
    law = HOULSBY if material.name == "cam_clay" else HENCKY
    lam, vec = np.linalg.eigh(np.array([[be[0], be[2]], [be[2], be[1]]]))
    eps = 0.5 * np.log(np.array([lam[1], lam[0], be[3]]))
    tau = np.zeros(3)
    elastic_stress(law, eps, material.parameters, tau)
    f, _, _ = yield_function(model, tau, internal, material.parameters, np.zeros(3))
    return f, eps, tau, vec


def test_j2_and_tresca_states_beyond_the_surface_return_radially():
    """A deviatoric elastic strain 3x the yield strain: back to f = 0, volume kept."""
    for spec in (VonMises(E=100e3, nu=0.3, Su=1e3), Tresca(E=100e3, nu=0.3, Su=1e3)):
        m = bind(spec)
        be = np.array([np.exp(2 * 0.03), np.exp(-2 * 0.03), 0.01, 1.0])
        history = np.array([[*be, 0.0]])
        f0, eps0, _, _ = _state(m, history[0, :4], 0.0)
        assert f0 > 0
        assert m.restore_admissible(history) == (1, 0)
        f1, eps1, _, _ = _state(m, history[0, :4], 0.0)
        assert abs(f1) < 1e-8 * spec.Su
        assert abs(eps1.sum() - eps0.sum()) < 1e-12  # volumetric strain unchanged
        # the correction is idempotent
        assert m.restore_admissible(history) == (0, 0)


def test_cam_clay_state_outside_raises_pc_and_keeps_the_stress():
    spec = CamClay(kappa_star=0.016, lambda_star=0.1, alpha=0.0, G0=400e3, p0=10e3, M=1.0,
                   pc0=70e3, sigma_v0=57.5e3, sigma_h0=28.9e3)  # fmt: skip
    m = bind(spec)
    history = m.initial_history(1).copy()
    be = history[0, :4].copy()
    be[0] *= np.exp(2 * 0.05)  # a large deviatoric stretch: far outside the surface
    be[1] *= np.exp(-2 * 0.05)
    history[0, :4] = be
    f0, _, tau0, _ = _state(m, history[0, :4], history[0, 4])
    assert f0 > 0
    assert m.restore_admissible(history) == (1, 0)
    f1, _, tau1, _ = _state(m, history[0, :4], history[0, 4])
    np.testing.assert_array_equal(tau0, tau1)  # the stress is kept
    pc = spec.preconsolidation_pressure * np.exp(-history[0, 4] / (0.1 - 0.016))
    assert pc > spec.preconsolidation_pressure and abs(f1) < 1e-9 * pc**2
