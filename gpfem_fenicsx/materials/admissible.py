"""Bring mapped Gauss-point states back inside the yield surface (after a history transfer).

A least-squares transfer between meshes mixes neighbouring states and can leave a point with
f(tau(b^e), q) > 0.  The correction keeps what equilibrium needs most and changes one thing:

- Cam clay: the stress is kept and the preconsolidation pressure raised to the surface
  through the point (f is linear in pc: f = A - p pc, so pc = A / p with A = f + p pc),
  the plastic volumetric strain following the hardening law
  eps_v^p = -(lambda* - kappa*) ln(pc / pc0) (hardening, as if the point had yielded).
- von Mises, Tresca: the deviatoric elastic log strain is scaled by s in (0, 1) so that
  f(tau(eps_vol / 3 + s eps_dev)) = 0 (bisection; for von Mises with Hencky elasticity this
  is the radial return), the principal axes kept.

States in tension beyond the Cam clay apex (p <= 0) cannot be corrected this way and are
counted apart.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .elasticity import elastic_stress
from .layout import P_FTOL, P_KAPPA_STAR, P_LAMBDA_STAR, P_MODEL, P_PC0
from .sloan import elastic_law
from .tensors import eig_sym2
from .yield_surfaces import CAM_CLAY, yield_function, yield_scale


@numba.njit(cache=True)
def _principal(be, eps):
    x1, x2, c, s = eig_sym2(be[0], be[1], be[2])
    eps[0] = 0.5 * math.log(x1)
    eps[1] = 0.5 * math.log(x2)
    eps[2] = 0.5 * math.log(be[3])
    return c, s


@numba.njit(cache=True)
def _rebuild(eps, c, s, be):
    x1, x2 = math.exp(2.0 * eps[0]), math.exp(2.0 * eps[1])
    be[0] = x1 * c * c + x2 * s * s
    be[1] = x1 * s * s + x2 * c * c
    be[2] = (x1 - x2) * c * s
    be[3] = math.exp(2.0 * eps[2])


@numba.njit(cache=True)
def return_to_surface(history, params):
    """Correct every point with f > FTOL scale in place; returns (corrected, uncorrectable).

    ``history`` rows: b^e (11, 22, 12, 33), then the internal variable (kappa or eps_v^p).
    """
    model = int(params[P_MODEL])
    law = elastic_law(model)
    ftol = params[P_FTOL]
    eps = np.zeros(3)
    trial = np.zeros(3)
    tau = np.zeros(3)
    grad = np.zeros(3)
    corrected = 0
    failed = 0
    for i in range(history.shape[0]):
        be = history[i, 0:4]
        internal = history[i, 4]
        c, s = _principal(be, eps)
        elastic_stress(law, eps, params, tau)
        f, _, _ = yield_function(model, tau, internal, params, grad)
        if f <= ftol * yield_scale(model, internal, params):
            continue
        if model == CAM_CLAY:
            p = -(tau[0] + tau[1] + tau[2]) / 3.0
            if p <= 0.0:
                failed += 1
                continue
            pc0 = params[P_PC0]
            lam_star, kap_star = params[P_LAMBDA_STAR], params[P_KAPPA_STAR]
            pc = pc0 * math.exp(-internal / (lam_star - kap_star))
            pc_new = (f + p * pc) / p
            history[i, 4] = -(lam_star - kap_star) * math.log(pc_new / pc0)
            corrected += 1
            continue
        vol = (eps[0] + eps[1] + eps[2]) / 3.0
        lo, hi = 0.0, 1.0
        for _ in range(60):  # bisection on the deviatoric scale
            mid = 0.5 * (lo + hi)
            for k in range(3):
                trial[k] = vol + mid * (eps[k] - vol)
            elastic_stress(law, trial, params, tau)
            fm, _, _ = yield_function(model, tau, internal, params, grad)
            if fm > 0.0:
                hi = mid
            else:
                lo = mid
        for k in range(3):
            trial[k] = vol + lo * (eps[k] - vol)
        _rebuild(trial, c, s, be)
        corrected += 1
    return corrected, failed
