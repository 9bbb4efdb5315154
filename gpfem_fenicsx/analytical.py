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
    return {
        "sigma_xy": float(sigma[0, 1]),
        "sigma_xx": float(sigma[0, 0]),
        "sigma_yy": float(sigma[1, 1]),
    }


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


def hencky_cylinder_expansion(a0: float, b0: float, a: float, E: float, nu: float) -> dict:
    """Plane-strain (lambda_z = 1) thick Hencky cylinder whose inner radius a0 is expanded to a.

    Unknowns along the reference radius R: r(R) and lambda_r = dr/dR (lambda_theta = r/R).
    Radial equilibrium in the current configuration, d sigma_r/dr + (sigma_r - sigma_theta)/r = 0,
    written in R (d/dR = lambda_r d/dr) with sigma_i = tau_i / J, J = lambda_r lambda_theta:

        r' = lambda_r,
        lambda_r' = [-lambda_r (sigma_r - sigma_theta)/r
                     - (d sigma_r/d lambda_theta)(lambda_r - lambda_theta)/R]
                    / (d sigma_r/d lambda_r),

    d sigma_r/d lambda_r = (lambda + 2G - tau_r)/(J lambda_r),
    d sigma_r/d lambda_theta = (lambda - tau_r)/(J lambda_theta).
    Shooting on lambda_r(a0) so that sigma_r(b0) = 0 (free outer face).

    Returns the inner Cauchy pressure p = -sigma_r(a0), the outer radius r(b0) and the
    radial Cauchy stress profile.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    lam, G = lame_constants(E, nu)

    def stresses(lr, lt):
        er, et = math.log(lr), math.log(lt)
        tr = lam * (er + et)
        tau_r, tau_t = tr + 2 * G * er, tr + 2 * G * et
        J = lr * lt
        return tau_r, tau_r / J, tau_t / J, J

    def rhs(R, y):
        r, lr = y
        lt = r / R
        tau_r, s_r, s_t, J = stresses(lr, lt)
        ds_dlr = (lam + 2 * G - tau_r) / (J * lr)
        ds_dlt = (lam - tau_r) / (J * lt)
        dlr = (-lr * (s_r - s_t) / r - ds_dlt * (lr - lt) / R) / ds_dlr
        return [lr, dlr]

    def shoot(lr0):
        sol = solve_ivp(rhs, (a0, b0), [a, lr0], rtol=1e-12, atol=1e-14, method="DOP853")
        if not sol.success:
            return math.nan, sol
        r, lr = sol.y[:, -1]
        return stresses(lr, r / b0)[1], sol

    # bracket the root by scanning lambda_r(a0)
    grid = np.linspace(0.15, 1.5, 28)
    values = [shoot(s)[0] for s in grid]
    root = None
    for s0, s1, v0, v1 in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if np.isfinite(v0) and np.isfinite(v1) and v0 * v1 < 0:
            root = brentq(lambda s: shoot(s)[0], s0, s1, xtol=1e-14, rtol=1e-14)
            break
    if root is None:
        raise RuntimeError("shooting found no root for lambda_r(a0)")
    _, sol = shoot(root)
    R = sol.t
    r, lr = sol.y
    sigma_r = np.array([stresses(x, y / z)[1] for x, y, z in zip(lr, r, R)])
    return {
        "inner_pressure": -sigma_r[0],
        "outer_radius": r[-1],
        "lambda_r_inner": root,
        "R": R,
        "sigma_r": sigma_r,
    }
