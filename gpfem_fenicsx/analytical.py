"""Closed forms and 1-D reference solutions used by the verification cases and the tests.

Stress tension-positive; Hencky material tau = lambda tr(eps) 1 + 2 G eps, eps = ln V.
"""

from __future__ import annotations

import math

import numpy as np


def lame_constants(E: float, nu: float) -> tuple[float, float]:
    """(lambda, G) from Young's modulus and Poisson's ratio."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def hencky_principal_cauchy(E: float, nu: float, stretches) -> np.ndarray:
    """Principal Cauchy stresses of a Hencky material for principal stretches (l1, l2, l3)."""
    lam, G = lame_constants(E, nu)
    eps = np.log(np.asarray(stretches, float))
    tau = lam * eps.sum() + 2 * G * eps
    return tau / np.prod(stretches)


def hencky_plane_strain_compression(E: float, nu: float, stretch: float) -> dict:
    """Plane-strain compression F = diag(lambda_x, stretch, 1) with sigma_xx = 0.

    tau_xx = lambda (ln lambda_x + ln stretch) + 2 G ln lambda_x = 0 gives
    ln lambda_x = -lambda ln(stretch) / (lambda + 2 G); sigma_yy = tau_yy / (lambda_x stretch).
    """
    lam, G = lame_constants(E, nu)
    lambda_x = math.exp(-lam * math.log(stretch) / (lam + 2 * G))
    sigma = hencky_principal_cauchy(E, nu, (lambda_x, stretch, 1.0))
    return {"lambda_x": lambda_x, "sigma_yy": float(sigma[1]), "sigma_zz": float(sigma[2])}


def hencky_simple_shear(E: float, nu: float, gamma: float) -> dict:
    """Cauchy stress of a Hencky material in simple shear F = [[1, gamma], [0, 1]] (J = 1).

    b = F F^T has eigenvalues x = 1 + gamma^2/2 +- gamma sqrt(1 + gamma^2/4) (x1 x2 = 1), so
    tr ln b = 0 and sigma = tau = G ln b: sigma_12 = G ln(x1) gamma / (x1 - x2) ... written
    through the spectral form of ln b.
    """
    _, G = lame_constants(E, nu)
    b = np.array([[1 + gamma**2, gamma], [gamma, 1.0]])
    w, v = np.linalg.eigh(b)
    log_b = (v * np.log(w)) @ v.T
    sigma = G * log_b
    return {"sigma_xy": float(sigma[0, 1]), "sigma_xx": float(sigma[0, 0]), "sigma_yy": float(sigma[1, 1])}


def lame_thick_cylinder(a: float, b: float, p: float, E: float, nu: float, r) -> dict:
    """Lamé plane-strain (eps_z = 0) thick cylinder, inner pressure p, outer face free.

    sigma_r = A - C/r^2, sigma_theta = A + C/r^2, A = p a^2/(b^2 - a^2), C = A b^2;
    u_r = (1 + nu)/E [(1 - 2 nu) A r + C / r].
    """
    r = np.asarray(r, float)
    A = p * a**2 / (b**2 - a**2)
    C = A * b**2
    return {
        "sigma_r": A - C / r**2,
        "sigma_theta": A + C / r**2,
        "u_r": (1 + nu) / E * ((1 - 2 * nu) * A * r + C / r),
    }
