"""Modified Cam clay (Roscoe & Burland 1968) on Houlsby hyperelasticity (numba).

p' = -m > 0 in compression, q_s = sqrt(3 J2):

    f = (q_s / M(theta))^2 + p' (p' - pc),   pc = pc0 exp(-eps_v^p / (lambda* - kappa*)),

associated flow, q = eps_v^p (plastic volumetric log strain, tension positive),
h = tr(df/dtau) = -(2 p' - pc), Hmod = p' pc (2 p' - pc) / (lambda* - kappa*) (positive on the
wet side, negative on the dry side: softening).  M is constant, or Lode dependent
(``P_LODE_FIT`` 1) with the smooth fit of Sheng, Sloan & Yu (2000) matching Mohr-Coulomb in
triaxial compression and extension:

    M(theta) = Mc (2 a^4 / (1 + a^4 - (1 - a^4) sin 3 theta))^(1/4),
    a = (3 - sin phi)/(3 + sin phi),  sin phi = 3 Mc / (6 + Mc).

f has units of stress^2; its tolerance is scaled by pc^2 (``yield_surfaces.yield_scale``).
The elastic law is ``elasticity``'s Houlsby; integrated by ``sloan``, ``implex`` or
``backward_euler``.
"""

import math

import numba

from .layout import P_KAPPA_STAR, P_LAMBDA_STAR, P_LODE_FIT, P_M, P_PC0
from .lode import lode_sin3


@numba.njit(cache=True)
def sheng_lode_factor(s3, Mc):
    """M(sin 3 theta) / Mc of Sheng et al (2000) and its derivative d(M/Mc)/d(sin 3 theta)."""
    sin_phi = 3.0 * Mc / (6.0 + Mc)
    a4 = ((3.0 - sin_phi) / (3.0 + sin_phi)) ** 4
    den = 1.0 + a4 - (1.0 - a4) * s3
    g = (2.0 * a4 / den) ** 0.25
    return g, 0.25 * g * (1.0 - a4) / den


@numba.njit(cache=True)
def preconsolidation(internal, params):
    """Pc = pc0 exp(-eps_v^p / (lambda* - kappa*))."""
    lam_star = params[P_LAMBDA_STAR]
    kap_star = params[P_KAPPA_STAR]  # Houlsby kappa*
    return params[P_PC0] * math.exp(-internal / (lam_star - kap_star))


@numba.njit(cache=True)
def yield_function(mean, s0, s1, s2, J2, internal, params, grad):
    """F of the stress (mean, s); writes df/dtau into ``grad``; returns (f, Hmod, h)."""
    Mc, lam_star, flag = params[P_M], params[P_LAMBDA_STAR], params[P_LODE_FIT]
    kap_star = params[P_KAPPA_STAR]
    pc = preconsolidation(internal, params)
    p = -mean
    M, dM = Mc, 0.0
    grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0  # d(sin 3 theta)/d tau, then df/dtau
    if flag > 0.5 and J2 > 0.0:
        s3 = lode_sin3(s0, s1, s2, J2, grad)
        g, dg = sheng_lode_factor(s3, Mc)
        M, dM = Mc * g, Mc * dg
    q2 = 3.0 * J2
    f = q2 / (M * M) + p * (p - pc)
    dp = -(2.0 * p - pc) / 3.0
    lode = -2.0 * q2 / (M * M * M) * dM
    grad[0] = 3.0 * s0 / (M * M) + dp + lode * grad[0]
    grad[1] = 3.0 * s1 / (M * M) + dp + lode * grad[1]
    grad[2] = 3.0 * s2 / (M * M) + dp + lode * grad[2]
    h = -(2.0 * p - pc)
    return f, p * pc * (2.0 * p - pc) / (lam_star - kap_star), h
