"""Isotropic hyperelastic update of one Gauss point, and the batched Hencky kernel.

Updated Lagrangian use: the kinematic input is the incremental deformation gradient f (from
the last converged configuration), the history is b^e_n, and the trial state is
b^e = f b^e_n f^T.  For pure elasticity b^e = F F^T is the total left Cauchy-Green tensor and

    tau = sum_i tau_i(eps) n_i (x) n_i,   eps_i = 1/2 ln x_i,

with x_i, n_i the principal values/directions of b^e and tau_i(eps) the principal law of
``elasticity`` (Hencky: tau_i = lambda eps_v + 2 G eps_i; Simo 1998, de Souza Neto et al 2008
sec 14.2).  Tangent: exact (analytic) d tau / d f, ``tensors.isotropic_tangent``.
"""

import math

import numba
import numpy as np

from .elasticity import HENCKY, elastic_modulus, elastic_stress
from .tensors import eig_sym2, from_principal, isotropic_tangent, push_forward


@numba.njit(cache=True, inline="always")
def spin_modulus(eps, tau, D):
    """(tau_1 - tau_2)/(eps_1 - eps_2), with its limit D11 - D12 at coalescent roots."""
    de = eps[0] - eps[1]
    if abs(de) > 1.0e-8:
        return (tau[0] - tau[1]) / de
    return D[0, 0] - D[0, 1]


@numba.njit(cache=True)
def point_workspace():
    """Scratch rows of ``hyperelastic_point``: x, eps, tau and the 3x3 modulus."""
    return np.empty((6, 3))


@numba.njit(cache=True)
def hyperelastic_point(law, f, be_n, params, stress, tangent, be_trial, ws):
    """Elastic update of one point; False if det f <= 0 or b^e is not positive definite.

    ``ws`` is a ``point_workspace()`` (no allocation per point).
    """
    if (f[0] * f[3] - f[1] * f[2]) * f[4] <= 0.0:
        return False
    push_forward(f, be_n, be_trial)
    x1, x2, c, s = eig_sym2(be_trial[0], be_trial[1], be_trial[2])
    if x2 <= 0.0 or be_trial[3] <= 0.0:
        return False
    x, eps, tau, D = ws[0], ws[1], ws[2], ws[3:6]
    x[0], x[1], x[2] = x1, x2, be_trial[3]
    eps[0], eps[1], eps[2] = 0.5 * math.log(x1), 0.5 * math.log(x2), 0.5 * math.log(x[2])
    elastic_stress(law, eps, params, tau)
    elastic_modulus(law, eps, params, D)
    from_principal(tau[0], tau[1], tau[2], c, s, stress)
    isotropic_tangent(f, be_n, x, c, s, D, spin_modulus(eps, tau, D), tangent)
    return True


@numba.njit(cache=True)
def hencky_update(f, history_n, params, stress, tangent, history_trial):
    """Batched Hencky update over Gauss points.

    Args:
        f: (n, 5) incremental deformation gradients.
        history_n: (n, 4) converged b^e.
        params: parameter vector (``layout``; elastic slots lambda, G).
        stress: (n, 4) output Kirchhoff stress tau.
        tangent: (n, 4, 5) output d tau / d f.
        history_trial: (n, 4) output trial b^e.

    Returns:
        Number of points with det f <= 0 (their outputs are NaN).
    """
    bad = 0
    ws = point_workspace()
    for i in range(f.shape[0]):
        if not hyperelastic_point(
            HENCKY, f[i], history_n[i], params, stress[i], tangent[i], history_trial[i], ws
        ):
            bad += 1
            stress[i, :] = np.nan
            tangent[i, :, :] = np.nan
    return bad
