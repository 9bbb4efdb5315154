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


def hencky_in_plane_pressure(E: float, nu: float, pressure: float) -> float:
    """In-plane stretch lambda of a plane-strain Hencky body under an all-round pressure p.

    F = diag(lambda, lambda, 1): tau_rr = 2 (lam + G) ln(lambda) and sigma_rr = tau_rr /
    lambda^2 = -p, solved by Newton on g(lambda) = 2 (lam + G) ln(lambda) + p lambda^2 from
    lambda = 1.  A root exists for p below (lam + G) e (the largest Cauchy pressure the law
    sustains in this mode, at ln(lambda) = -1/2); the root returned is the one above e^-1/2.
    """
    lam, G = lame_constants(E, nu)
    k = 2.0 * (lam + G)
    if not pressure < 0.5 * k * math.e:
        raise ValueError(f"no in-plane Hencky equilibrium at p = {pressure:g} Pa")
    stretch = 1.0
    for _ in range(60):
        g = k * math.log(stretch) + pressure * stretch**2
        step = g / (k / stretch + 2.0 * pressure * stretch)
        stretch -= step
        if abs(step) <= 1e-15 * stretch:
            break
    return stretch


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


def tresca_cavity_expansion(a0: float, b0: float, a: float, G: float, Su: float) -> dict:
    """Plane-strain cylindrical cavity in incompressible Hencky-Tresca soil, expanded a0 -> a.

    Derived here (large strain, exact for an incompressible material).  Incompressibility
    and eps_z = 0 fix the motion: r^2 - R^2 = c = a^2 - a0^2 for every particle, so the
    principal axes stay radial/hoop and each point follows an isochoric path with log strains
    (eps_r, eps_theta, eps_z) = (-eps, eps, 0), eps = ln(r/R) = -ln(1 - c/r^2) / 2.  On such a
    coaxial path Hencky elasticity with multiplicative plasticity is exactly small-strain
    plasticity in log strains, so the Kirchhoff (= Cauchy, J = 1) deviator is
    s(eps) = sigma_theta - sigma_r = min(4 G eps, 2 Su) (Tresca, tau_z the mean: Lode angle 0,
    away from the rounded corners).  Radial equilibrium d sigma_r/dr = s/r with
    dr/r = -d eps / (exp(2 eps) - 1) gives the cavity pressure over the outer face (free):

        p(a) = int_{eps_b}^{eps_a} s(eps) / (exp(2 eps) - 1) d eps,

    eps_a = ln(a/a0), eps_b = ln(b/b0), b^2 = b0^2 + c.  The plastic part integrates in closed
    form, Su [ln(1 - exp(-2 eps))] between its limits; the elastic part by Gauss-Legendre.
    As a/a0 -> infinity and b0 -> infinity it tends to Su (1 + ln(G/Su)) (Gibson & Anderson).

    Returns the inner pressure, the outer radius and the elastic-plastic radius.
    """
    c = a * a - a0 * a0
    b = math.sqrt(b0 * b0 + c)
    eps_a, eps_b = math.log(a / a0), math.log(b / b0)
    eps_y = Su / (2.0 * G)
    pressure = 0.0
    top = min(eps_y, eps_a)
    if top > eps_b:  # elastic zone: 4 G eps / (exp(2 eps) - 1), smooth, -> 2 G as eps -> 0
        x, w = np.polynomial.legendre.leggauss(40)
        eps = 0.5 * (top - eps_b) * x + 0.5 * (top + eps_b)
        pressure += 0.5 * (top - eps_b) * float(np.sum(w * 4.0 * G * eps / np.expm1(2.0 * eps)))
    low = max(eps_y, eps_b)
    if eps_a > low:  # plastic zone: 2 Su / (exp(2 eps) - 1) = Su d/d eps ln(1 - exp(-2 eps))
        pressure += Su * (math.log(-math.expm1(-2.0 * eps_a)) - math.log(-math.expm1(-2.0 * low)))
    plastic_radius = math.sqrt(c / -math.expm1(-2.0 * eps_y)) if eps_a > eps_y else a
    return {"inner_pressure": pressure, "outer_radius": b, "plastic_radius": plastic_radius}


# --------------------------------------------------------------------------- consolidation
def terzaghi_pressure(depth_ratio, Tv: float, terms: int = 200) -> np.ndarray:
    """Terzaghi's excess pore pressure u / u0 at Z = z / H_dr from the drained face.

    u / u0 = sum_m (2 / M) sin(M Z) exp(-M^2 Tv), M = pi (2 m + 1) / 2 (references.md).
    """
    Z = np.asarray(depth_ratio, dtype=float)
    m = np.arange(terms)
    M = np.pi * (2 * m + 1) / 2
    return np.sum(2.0 / M * np.sin(np.multiply.outer(Z, M)) * np.exp(-(M**2) * Tv), axis=-1)


def terzaghi_degree(Tv: float, terms: int = 200) -> float:
    """Average degree of consolidation U = 1 - sum_m (2 / M^2) exp(-M^2 Tv)."""
    M = np.pi * (2 * np.arange(terms) + 1) / 2
    return float(1.0 - np.sum(2.0 / M**2 * np.exp(-(M**2) * Tv)))


def poroelastic_constants(E: float, nu: float, porosity: float, water_modulus: float) -> dict:
    """Skeleton and undrained constants for incompressible grains (Biot alpha = 1).

    Biot modulus M_B = K_w / n; Skempton B = M_B / (K + M_B); undrained bulk modulus
    K_u = K + M_B; nu_u = (3 K_u - 2 G) / (2 (3 K_u + G)).
    """
    K = E / (3 * (1 - 2 * nu))
    G = E / (2 * (1 + nu))
    MB = water_modulus / porosity
    Ku = K + MB
    return {"K": K, "G": G, "B": MB / (K + MB), "Ku": Ku,
            "nu_u": (3 * Ku - 2 * G) / (2 * (3 * Ku + G))}  # fmt: skip


def mandel_roots(nu: float, nu_u: float, n: int = 60) -> np.ndarray:
    """The first n positive roots of tan(a) = (1 - nu) / (nu_u - nu) a (Cheng & Detournay 1988).

    One root lies in each interval (k pi, k pi + pi / 2) for k >= 0 when the slope exceeds 1
    (nu_u > nu); found by bisection on sin(a) - c a cos(a).
    """
    c = (1 - nu) / (nu_u - nu)
    roots = []
    for k in range(n):
        lo, hi = k * np.pi + 1e-12, k * np.pi + np.pi / 2 - 1e-12
        g = lambda a: np.sin(a) - c * a * np.cos(a)  # noqa: E731
        glo = g(lo)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if np.sign(g(mid)) == np.sign(glo):
                lo, glo = mid, g(mid)
            else:
                hi = mid
        roots.append(0.5 * (lo + hi))
    return np.array(roots)


def mandel_pressure(x_over_a, t_star: float, sigma: float, B: float, nu: float, nu_u: float,
                    n: int = 60) -> np.ndarray:  # fmt: skip
    """Mandel's pore pressure p(x, t) (compression positive), t* = c t / a^2.

    p = (2 sigma B (1 + nu_u) / 3) sum_n [sin a_n / (a_n - sin a_n cos a_n)]
        (cos(a_n x / a) - cos a_n) exp(-a_n^2 t*)   (references.md; sigma the platen stress).
    """
    a = mandel_roots(nu, nu_u, n)
    X = np.asarray(x_over_a, dtype=float)
    coef = np.sin(a) / (a - np.sin(a) * np.cos(a)) * np.exp(-(a**2) * t_star)
    terms = coef * (np.cos(np.multiply.outer(X, a)) - np.cos(a))
    return 2 * sigma * B * (1 + nu_u) / 3 * np.sum(terms, axis=-1)


def mandel_vertical_strain_terms(nu: float, nu_u: float, n: int = 60):
    """Mandel's platen strain as (constant, coefficients, roots), per unit sigma / G.

    eps_yy = -sigma (1 - nu) / (2 G) + sigma (1 - nu_u) / G sum_n
    [sin a_n cos a_n / (a_n - sin a_n cos a_n)] exp(-a_n^2 t*) (sigma > 0 compressive), so
    eps_yy G / sigma = constant + sum_n coef_n exp(-a_n^2 t*).
    """
    a = mandel_roots(nu, nu_u, n)
    coef = (1 - nu_u) * np.sin(a) * np.cos(a) / (a - np.sin(a) * np.cos(a))
    return -(1 - nu) / 2, coef, a


def mandel_consolidation_coefficient(mobility: float, B: float, G: float, nu: float,
                                     nu_u: float) -> float:  # fmt: skip
    """Mandel's c = 2 k B^2 G (1 - nu)(1 + nu_u)^2 / (9 (1 - nu_u)(nu_u - nu)), k = k/gamma_w."""
    return 2 * mobility * B**2 * G * (1 - nu) * (1 + nu_u) ** 2 / (9 * (1 - nu_u) * (nu_u - nu))
