"""Isotropic hyperelastic laws in principal elastic log strains (numba).

Both laws are written once in 3D principal form: eps_i = 1/2 ln x_i with x_i the principal
values of b^e; the Kirchhoff stress is coaxial, tau_i = d psi / d eps_i, and the principal
modulus is D_ij = d tau_i / d eps_j (symmetric, from one free energy psi).

Hencky (law HENCKY; de Souza Neto et al 2008, sec 14.2):
    psi = lambda/2 (eps_v)^2 + G |eps|^2,  tau_i = lambda eps_v + 2 G eps_i,
    D_ij = lambda + 2 G delta_ij.

Houlsby (1985) pressure-dependent hyperelasticity (law HOULSBY; Borja & Tamagnini 1998), with
eps_v = sum eps_i (tension positive), e_i = eps_i - eps_v/3, S = |e|^2 = sum e_i^2,
w = p0 exp(-eps_v/kappa*):

    psi = kappa* w + (G0 + alpha w) S

    tau_i = pi' + 2 G e_i,   pi' = d psi/d eps_v = -w (1 + alpha S / kappa*),
                             G   = G0 + alpha w.

Both the pressure-shear coupling in pi' and the pressure-dependent shear modulus come from
the single coupling term alpha w S, so the law is conservative.  The seed slides print
``alpha kappa*`` in G; the energy-consistent form (Houlsby 1985, and the original G-PFEM code)
has ``alpha p0``, used here.  Modulus:

    D_ij = (w/kappa*)(1 + alpha S/kappa*) - (2 alpha w/kappa*)(e_i + e_j)
           + 2 G (delta_ij - 1/3).

Elastic parameters (``layout``): Hencky (P_LAME, P_SHEAR), Houlsby
(kappa*, alpha, G0, p0).
"""

import math

import numba
import numpy as np

from .layout import P_ALPHA, P_G0, P_KAPPA_STAR, P_LAME, P_P0, P_SHEAR

HENCKY, HOULSBY = 0, 1


@numba.njit(cache=True)
def elastic_stress(law, eps, params, tau):
    """Principal Kirchhoff stresses tau_i(eps) of the law."""
    if law == HENCKY:
        lam, G = params[P_LAME], params[P_SHEAR]
        tr = eps[0] + eps[1] + eps[2]
        for i in range(3):
            tau[i] = lam * tr + 2.0 * G * eps[i]
        return
    kap, alpha, G0, p0 = params[P_KAPPA_STAR], params[P_ALPHA], params[P_G0], params[P_P0]
    ev = eps[0] + eps[1] + eps[2]
    e0, e1, e2 = eps[0] - ev / 3.0, eps[1] - ev / 3.0, eps[2] - ev / 3.0
    S = e0 * e0 + e1 * e1 + e2 * e2
    w = p0 * math.exp(-ev / kap)
    pi = -w * (1.0 + alpha * S / kap)
    G = G0 + alpha * w
    tau[0], tau[1], tau[2] = pi + 2.0 * G * e0, pi + 2.0 * G * e1, pi + 2.0 * G * e2


@numba.njit(cache=True)
def elastic_modulus(law, eps, params, D):
    """Principal modulus D_ij = d tau_i / d eps_j (3x3) of the law at eps."""
    if law == HENCKY:
        lam, G = params[P_LAME], params[P_SHEAR]
        for i in range(3):
            for j in range(3):
                D[i, j] = lam + (2.0 * G if i == j else 0.0)
        return
    kap, alpha, G0, p0 = params[P_KAPPA_STAR], params[P_ALPHA], params[P_G0], params[P_P0]
    ev = eps[0] + eps[1] + eps[2]
    third = ev / 3.0
    S = (eps[0] - third) ** 2 + (eps[1] - third) ** 2 + (eps[2] - third) ** 2
    w = p0 * math.exp(-ev / kap)
    G = G0 + alpha * w
    bulk = (w / kap) * (1.0 + alpha * S / kap)
    coupling = 2.0 * alpha * w / kap
    for i in range(3):
        for j in range(3):
            e_ij = eps[i] + eps[j] - 2.0 * third  # e_i + e_j
            D[i, j] = bulk - coupling * e_ij + 2.0 * G * ((1.0 if i == j else 0.0) - 1.0 / 3.0)


@numba.njit(cache=True)
def invert_elastic_stress(law, tau_target, params, eps):
    """Elastic log strains with tau(eps) = tau_target (Newton; initial stress states).

    Returns False if Newton does not reach |tau - tau_target| <= 1e-12 max|tau_target|.
    """
    tau = np.empty(3)
    D = np.empty((3, 3))
    r = np.empty(3)
    scale = max(abs(tau_target[0]), abs(tau_target[1]), abs(tau_target[2]), 1e-300)
    for i in range(3):
        eps[i] = 0.0
    if law == HOULSBY:  # start on the pressure branch: eps_v = -kappa* ln(p'/p0)
        p = -(tau_target[0] + tau_target[1] + tau_target[2]) / 3.0
        if p <= 0.0:
            return False
        ev = -params[P_KAPPA_STAR] * math.log(p / params[P_P0])
        for i in range(3):
            eps[i] = ev / 3.0
    for _ in range(100):
        elastic_stress(law, eps, params, tau)
        err = 0.0
        for i in range(3):
            r[i] = tau_target[i] - tau[i]
            err = max(err, abs(r[i]))
        if err <= 1e-12 * scale:
            return True
        elastic_modulus(law, eps, params, D)
        d = np.linalg.solve(D, r)
        step = 1.0
        for i in range(3):  # keep the volumetric update modest (exponential law)
            step = min(step, 0.5 / max(abs(d[i]), 1e-300) if abs(d[i]) > 0.5 else 1.0)
        for i in range(3):
            eps[i] += step * d[i]
    return False
