"""The yield surface of a model id, in principal Kirchhoff stresses (numba dispatch).

Each model (``von_mises``, ``tresca``, ``cam_clay``) has one scalar internal variable q with
dq = h dlambda and associated flow, m = df/dtau.  ``yield_function`` returns f, writes df/dtau
and returns the plastic modulus Hmod = -(df/dq) h and h, so that the consistency condition
reads dlambda = a.D.deps / (a.D.a + Hmod) for every model.  Invariants: ``lode``.
"""

import math

import numba

from . import cam_clay, tresca, von_mises
from .cam_clay import preconsolidation, sheng_lode_factor
from .layout import P_SU
from .lode import SQRT3
from .tresca import lode_factor

VON_MISES = 1
TRESCA = 2
CAM_CLAY = 3

__all__ = ["CAM_CLAY", "SQRT3", "TRESCA", "VON_MISES", "flow_curvature", "lode_factor",
           "preconsolidation", "sheng_lode_factor", "yield_function", "yield_scale"]  # fmt: skip


@numba.njit(cache=True)
def yield_scale(model, internal, params):
    """Scale of f for its tolerance: Su (J2, Tresca) or pc^2 (Cam clay)."""
    if model == CAM_CLAY:
        pc = preconsolidation(internal, params)
        return pc * pc
    return params[P_SU]


@numba.njit(cache=True)
def yield_function(model, tau, internal, params, grad):
    """f(tau, q) of the model; writes df/dtau into ``grad``; returns (f, Hmod, h)."""
    mean = (tau[0] + tau[1] + tau[2]) / 3.0
    s0, s1, s2 = tau[0] - mean, tau[1] - mean, tau[2] - mean
    J2 = 0.5 * (s0 * s0 + s1 * s1 + s2 * s2)
    if model == CAM_CLAY:
        return cam_clay.yield_function(mean, s0, s1, s2, J2, internal, params, grad)
    if model == VON_MISES:
        return von_mises.yield_function(s0, s1, s2, J2, internal, params, grad)
    return tresca.yield_function(s0, s1, s2, J2, internal, params, grad)


@numba.njit(cache=True)
def flow_curvature(model, tau, params, direction):
    """Curvature of the flow direction: da/dtau = c e e^T (von Mises, Tresca); returns c.

    Writes the unit vector e into ``direction``.

    Both are f = sqrt(J2) K(theta) - k.  In polar coordinates (rho = |s| = sqrt(2 J2), phi)
    of the deviatoric plane the Hessian of f is (K + K'') / (sqrt(2) rho) e_phi e_phi (the
    radial and mixed terms cancel), K'' = d^2 K / d theta^2, e_phi the unit deviatoric
    vector normal to s: e_phi = (1, 1, 1)/sqrt(3) x s/|s|.  K + K'' is sqrt(3) for von Mises
    and ``tresca.corner_curvature`` for Tresca.  Not for Cam clay (returns 0).
    """
    mean = (tau[0] + tau[1] + tau[2]) / 3.0
    s0, s1, s2 = tau[0] - mean, tau[1] - mean, tau[2] - mean
    J2 = 0.5 * (s0 * s0 + s1 * s1 + s2 * s2)
    direction[0], direction[1], direction[2] = 0.0, 0.0, 0.0
    if J2 <= 0.0 or model == CAM_CLAY:
        return 0.0
    rho = math.sqrt(2.0 * J2)
    r0, r1, r2 = s0 / rho, s1 / rho, s2 / rho
    w = 1.0 / SQRT3
    direction[0] = w * (r2 - r1)
    direction[1] = w * (r0 - r2)
    direction[2] = w * (r1 - r0)
    if model == VON_MISES:
        curvature = SQRT3
    else:
        curvature = tresca.corner_curvature(s0, s1, s2, J2, params)
        if curvature == 0.0:
            return 0.0
    return curvature / (math.sqrt(2.0) * rho)
