"""Tresca plasticity with rounded corners and linear isotropic hardening (numba).

f = sqrt(J2) K(theta) - (Su + H kappa), K = cos(theta) (then sqrt(J2) cos(theta) =
(tau_max - tau_min)/2), associated flow, q = kappa, h = 1.  The corners at theta = +-30 deg
are rounded as in Sloan & Booker (1986) / Abbo & Sloan (1995): for |theta| > theta_T,
K = A - B sin(3 theta) with A, B such that K and dK/dtheta are continuous at theta_T, so the
surface is C1 and the gradient never divides by cos(3 theta).  In plane-strain flow theta = 0
and the rounding has no effect; at the triaxial corners the strength changes by
cos 30 / K(30) - 1 (-1.0 % for the default theta_T = 28 deg, -0.1 % for 29.8).
Integrated by ``sloan``, ``implex`` or ``backward_euler`` (closed form on the flat sides,
Newton on the rounded corners).
"""

import math

import numba

from .layout import P_CORNER_A, P_CORNER_B, P_CORNER_SIN3, P_HARDENING, P_SU
from .lode import SQRT3, lode_sin3


def rounding_constants(theta_t_deg: float) -> tuple[float, float, float]:
    """(sin 3 theta_T, A, |B|) of the rounded corners K = A - B sin 3 theta.

    B = sign(sin 3 theta) sin(theta_T) / (3 cos 3 theta_T) and A = cos theta_T + |B| sin 3
    theta_T make K and dK/dtheta continuous at |theta| = theta_T (Abbo & Sloan 1995).  The
    parameter vector carries them (``layout``), so the kernels evaluate no trigonometric
    function of theta_T.
    """
    theta_t = math.radians(theta_t_deg)
    sin3 = math.sin(3.0 * theta_t)
    b = math.sin(theta_t) / (3.0 * math.cos(3.0 * theta_t))
    return sin3, math.cos(theta_t) + b * sin3, b


@numba.njit(cache=True)
def rounded_factor(s3, sin3_t, A, b):
    """K(sin 3 theta) and dK/d(sin 3 theta) of the rounded surface (``rounding_constants``)."""
    if abs(s3) <= sin3_t:
        theta = math.asin(s3) / 3.0
        return math.cos(theta), -math.sin(theta) / (3.0 * math.sqrt(1.0 - s3 * s3))
    B = b if s3 > 0 else -b
    return A - B * s3, -B


def lode_factor(s3: float, theta_t_deg: float) -> tuple[float, float]:
    """K(sin 3 theta) and dK/d(sin 3 theta) for the rounded Tresca surface of theta_T."""
    return rounded_factor(s3, *rounding_constants(theta_t_deg))


@numba.njit(cache=True)
def yield_function(s0, s1, s2, J2, internal, params, grad):
    """F of the deviatoric stress s; writes df/dtau into ``grad``; returns (f, Hmod, h)."""
    Su, H = params[P_SU], params[P_HARDENING]
    q = math.sqrt(J2)
    if q <= 0.0:
        grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0
        return -(Su + H * internal), H, 1.0
    s3 = lode_sin3(s0, s1, s2, J2, grad)  # d(sin 3 theta)/d tau, then df/dtau in place
    K, dK = rounded_factor(s3, params[P_CORNER_SIN3], params[P_CORNER_A], params[P_CORNER_B])
    f = q * K - (Su + H * internal)
    grad[0] = K * s0 / (2.0 * q) + q * dK * grad[0]
    grad[1] = K * s1 / (2.0 * q) + q * dK * grad[1]
    grad[2] = K * s2 / (2.0 * q) + q * dK * grad[2]
    return f, H, 1.0


@numba.njit(cache=True)
def corner_curvature(s0, s1, s2, J2, params):
    """K + K'' of the surface at this stress (``yield_surfaces.flow_curvature``).

    0 on the flat sides, A + 8 B sin 3 theta on the rounded corners (K = A - B sin 3 theta,
    ``lode_factor``).
    """
    s3 = min(1.0, max(-1.0, -1.5 * SQRT3 * s0 * s1 * s2 / (J2 * math.sqrt(J2))))
    if abs(s3) <= params[P_CORNER_SIN3]:
        return 0.0
    return params[P_CORNER_A] + 8.0 * params[P_CORNER_B] * abs(s3)
