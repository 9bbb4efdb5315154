"""IMPLEX integration (Oliver, Huespe & Cante 2008) of the elastoplastic models.

The stress of step n+1 uses the plastic multiplier extrapolated from the last converged
step, dlambda_bar = (dlambda_n / dt_n) dt_{n+1}, and the flow direction of the converged state
(the seed's slide "Implex"):

    b^e = f exp(-dlambda_bar m_n) b^e_n exp(-dlambda_bar m_n) f^T,   m_n = df/dtau (tau_n),

which, m_n being coaxial with b^e_n, is the elastic push-forward of the corrected state
b^e_* with principal log strains eps_n - dlambda_bar m_n.  The stress map is therefore
hyperelastic in f: its tangent is the analytic elastic tangent about b^e_*, symmetric and
positive definite, so Newton converges as for an elastic solid.  The history of the step
(b^e, the internal variable and the new rate dlambda / dt) comes from the standard explicit
(Sloan) integration of the same f, the "implicit" stage of IMPLEX; the yield condition is thus
met at the converged states while the equilibrium stress is first order in the step size.

History layout: b^e (4), internal variable (1), plastic-multiplier rate dlambda/dt (1).
"""

import math

import numba
import numpy as np

from .elasticity import elastic_stress
from .hencky import hyperelastic_point, point_workspace
from .layout import P_DT, P_MODEL
from .sloan import elastic_law, plastic_point, trial_is_elastic, workspace
from .tensors import eig_sym2, from_principal, push_forward
from .yield_surfaces import yield_function


@numba.njit(cache=True)
def extrapolated_state(hist_n, params, out):
    """b^e_* of the extrapolated multiplier (writes 4 components into ``out``)."""
    dlam = hist_n[5] * params[P_DT]
    if dlam <= 0.0:
        out[:] = hist_n[:4]
        return
    model = int(params[P_MODEL])
    y1, y2, c0, s0 = eig_sym2(hist_n[0], hist_n[1], hist_n[2])
    eps = np.array([0.5 * math.log(y1), 0.5 * math.log(y2), 0.5 * math.log(hist_n[3])])
    tau = np.empty(3)
    a = np.empty(3)
    elastic_stress(elastic_law(model), eps, params, tau)
    yield_function(model, tau, hist_n[4], params, a)
    from_principal(math.exp(2.0 * (eps[0] - dlam * a[0])), math.exp(2.0 * (eps[1] - dlam * a[1])),
                   math.exp(2.0 * (eps[2] - dlam * a[2])), c0, s0, out)  # fmt: skip


@numba.njit(cache=True)
def implex_update(f, history_n, params, stress, tangent, history_trial):
    """Batched IMPLEX update (contract of ``hencky_update``); history (b^e, internal, rate)."""
    n = f.shape[0]
    model = int(params[P_MODEL])
    law = elastic_law(model)
    dt = params[P_DT]
    plan_n, plan_dt, plan_drift, W, D, W5, _, _ = workspace(history_n.shape[1])
    b_star = np.empty(4)
    scratch = np.empty(4)
    sink = np.empty(4)
    pws = point_workspace()
    bad = 0
    for i in range(n):
        extrapolated_state(history_n[i], params, b_star)
        ok = hyperelastic_point(law, f[i], b_star, params, stress[i], tangent[i], scratch, pws)
        if ok:
            if trial_is_elastic(f[i], history_n[i], params, W, W5):
                push_forward(f[i], history_n[i, :4], history_trial[i, :4])
                history_trial[i, 4] = history_n[i, 4]
                history_trial[i, 5] = 0.0
            else:
                ok, _, dlam = plastic_point(f[i], history_n[i], params, False, plan_n, plan_dt,
                                            plan_drift, sink, history_trial[i], W, D,
                                            W5)  # fmt: skip
                history_trial[i, 5] = dlam / dt
        if not ok:
            bad += 1
            stress[i, :] = np.nan
            tangent[i, :, :] = np.nan
    return bad
