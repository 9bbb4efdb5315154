"""von Mises (J2) plasticity with linear isotropic hardening (numba).

f = sqrt(3 J2) - sqrt(3) (Su + H kappa), associated flow, q = kappa (the accumulated plastic
multiplier), h = 1; the Hessian of f is sqrt(3) / (sqrt(2) rho) e_phi e_phi (``tresca``'s
``curvature``).  Integrated by ``sloan`` (explicit substepping), ``implex`` or the closed-form
radial return of ``backward_euler``.
"""

import math

import numba

from .layout import P_HARDENING, P_SU
from .lode import SQRT3


@numba.njit(cache=True)
def yield_function(s0, s1, s2, J2, internal, params, grad):
    """F of the deviatoric stress s; writes df/dtau into ``grad``; returns (f, Hmod, h)."""
    Su, H = params[P_SU], params[P_HARDENING]
    q = math.sqrt(J2)
    f = SQRT3 * q - SQRT3 * (Su + H * internal)
    if q > 0.0:
        c = SQRT3 / (2.0 * q)
        grad[0], grad[1], grad[2] = c * s0, c * s1, c * s2
    else:
        grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0
    return f, SQRT3 * H, 1.0
