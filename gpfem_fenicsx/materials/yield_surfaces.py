"""Yield surfaces, flow directions and hardening in principal Kirchhoff stresses (numba).

Invariants (tension positive): mean m = tr(tau)/3, s = tau - m, J2 = s.s/2, J3 = s1 s2 s3,
Lode angle sin(3 theta) = -(3 sqrt(3)/2) J3 / J2^(3/2), so theta = +30 deg in triaxial
compression (one principal stress more compressive than the other two) and -30 in extension.
Associated flow, m = df/dtau, everywhere.  Each model has one scalar internal variable q with
dq = h dlambda; ``yield_function`` returns f, writes df/dtau and returns the plastic modulus
Hmod = -(df/dq) h and h, so that the consistency condition reads
dlambda = a.D.deps / (a.D.a + Hmod) for every model.

* von Mises: f = sqrt(3 J2) - sqrt(3) (Su + H kappa); q = kappa (accumulated multiplier), h = 1.
* Tresca: f = sqrt(J2) K(theta) - (Su + H kappa), K = cos(theta) (then sqrt(J2) cos(theta)
  = (tau_max - tau_min)/2).  The corners at theta = +-30 deg are rounded as in Sloan & Booker
  (1986) / Abbo & Sloan (1995): for |theta| > theta_T, K = A - B sin(3 theta) with A, B such
  that K and dK/dtheta are continuous at theta_T, so the surface is C1 and the gradient never
  divides by cos(3 theta).  In plane-strain flow theta = 0 and the rounding has no effect; at
  the triaxial corners the strength changes by cos 30 / K(30) - 1 (-1.0 % for the default
  theta_T = 28 deg, -0.1 % for 29.8).
* Modified Cam clay (Roscoe & Burland 1968), p' = -m > 0 in compression, q_s = sqrt(3 J2):

      f = (q_s / M(theta))^2 + p' (p' - pc),   pc = pc0 exp(-eps_v^p / (lambda* - kappa*)),

  q = eps_v^p (plastic volumetric log strain, tension positive), h = tr(df/dtau) = -(2 p' - pc),
  Hmod = p' pc (2 p' - pc) / (lambda* - kappa*) (positive on the wet side, negative on the dry
  side: softening).  M is constant, or Lode dependent (flag 1) with the smooth fit of Sheng,
  Sloan & Yu (2000) matching Mohr-Coulomb in triaxial compression and extension:

      M(theta) = Mc (2 a^4 / (1 + a^4 - (1 - a^4) sin 3 theta))^(1/4),
      a = (3 - sin phi)/(3 + sin phi),  sin phi = 3 Mc / (6 + Mc).

  f has units of stress^2; its tolerance is scaled by pc^2 (``yield_scale``).
"""

import math

import numba

from .layout import P_ELASTIC, P_YIELD

VON_MISES = 1
TRESCA = 2
CAM_CLAY = 3
SQRT3 = math.sqrt(3.0)


@numba.njit(cache=True)
def lode_factor(s3, theta_t_deg):
    """K(sin 3 theta) and dK/d(sin 3 theta) for the rounded Tresca surface."""
    theta_t = theta_t_deg * math.pi / 180.0
    s3t = math.sin(3.0 * theta_t)
    if abs(s3) <= s3t:
        theta = math.asin(s3) / 3.0
        return math.cos(theta), -math.sin(theta) / (3.0 * math.sqrt(1.0 - s3 * s3))
    sign = 1.0 if s3 > 0 else -1.0
    B = sign * math.sin(theta_t) / (3.0 * math.cos(3.0 * theta_t))
    A = math.cos(theta_t) + B * sign * s3t
    return A - B * s3, -B


@numba.njit(cache=True)
def sheng_lode_factor(s3, Mc):
    """M(sin 3 theta) / Mc of Sheng et al (2000) and its derivative d(M/Mc)/d(sin 3 theta)."""
    sin_phi = 3.0 * Mc / (6.0 + Mc)
    a4 = ((3.0 - sin_phi) / (3.0 + sin_phi)) ** 4
    den = 1.0 + a4 - (1.0 - a4) * s3
    g = (2.0 * a4 / den) ** 0.25
    return g, 0.25 * g * (1.0 - a4) / den


@numba.njit(cache=True, inline="always")
def _lode_sin3(s0, s1, s2, J2, grad3):
    """Return sin 3 theta and write d(sin 3 theta)/d tau into grad3; needs J2 > 0."""
    q = math.sqrt(J2)
    J3 = s0 * s1 * s2
    s3 = -1.5 * SQRT3 * J3 / (J2 * q)
    # dJ3/dtau_i = s_j s_k - (2/3) J2 = s_i^2 - (2/3) J2 (deviatoric part of s^2); dJ2 = s
    c1 = -1.5 * SQRT3 / (J2 * q)
    c2 = 1.5 * J3 / J2
    grad3[0] = c1 * (s0 * s0 - 2.0 * J2 / 3.0 - c2 * s0)
    grad3[1] = c1 * (s1 * s1 - 2.0 * J2 / 3.0 - c2 * s1)
    grad3[2] = c1 * (s2 * s2 - 2.0 * J2 / 3.0 - c2 * s2)
    return min(1.0, max(-1.0, s3))


@numba.njit(cache=True)
def preconsolidation(internal, params):
    """Cam clay pc = pc0 exp(-eps_v^p / (lambda* - kappa*))."""
    lam_star = params[P_YIELD + 1]
    kap_star = params[P_ELASTIC]  # Houlsby kappa*
    return params[P_YIELD + 2] * math.exp(-internal / (lam_star - kap_star))


@numba.njit(cache=True)
def yield_scale(model, internal, params):
    """Scale of f for its tolerance: Su (J2, Tresca) or pc^2 (Cam clay)."""
    if model == CAM_CLAY:
        pc = preconsolidation(internal, params)
        return pc * pc
    return params[P_YIELD]


@numba.njit(cache=True)
def yield_function(model, tau, internal, params, grad):
    """f(tau, q); writes df/dtau into ``grad``; returns (f, Hmod, h) (see module docstring)."""
    mean = (tau[0] + tau[1] + tau[2]) / 3.0
    s0, s1, s2 = tau[0] - mean, tau[1] - mean, tau[2] - mean
    J2 = 0.5 * (s0 * s0 + s1 * s1 + s2 * s2)
    if model == CAM_CLAY:
        Mc, lam_star, flag = params[P_YIELD], params[P_YIELD + 1], params[P_YIELD + 3]
        kap_star = params[P_ELASTIC]
        pc = preconsolidation(internal, params)
        p = -mean
        M, dM = Mc, 0.0
        grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0  # d(sin 3 theta)/d tau, then df/dtau
        if flag > 0.5 and J2 > 0.0:
            s3 = _lode_sin3(s0, s1, s2, J2, grad)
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
    Su, H = params[P_YIELD], params[P_YIELD + 1]
    q = math.sqrt(J2)
    if model == VON_MISES:
        f = SQRT3 * q - SQRT3 * (Su + H * internal)
        if q > 0.0:
            c = SQRT3 / (2.0 * q)
            grad[0], grad[1], grad[2] = c * s0, c * s1, c * s2
        else:
            grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0
        return f, SQRT3 * H, 1.0
    # Tresca, rounded corners
    if q <= 0.0:
        grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0
        return -(Su + H * internal), H, 1.0
    s3 = _lode_sin3(s0, s1, s2, J2, grad)  # d(sin 3 theta)/d tau, then df/dtau in place
    K, dK = lode_factor(s3, params[P_YIELD + 2])
    f = q * K - (Su + H * internal)
    grad[0] = K * s0 / (2.0 * q) + q * dK * grad[0]
    grad[1] = K * s1 / (2.0 * q) + q * dK * grad[1]
    grad[2] = K * s2 / (2.0 * q) + q * dK * grad[2]
    return f, H, 1.0


@numba.njit(cache=True)
def flow_curvature(model, tau, params, direction):
    """Curvature of the flow direction: da/dtau = c e e^T (von Mises, Tresca); returns c.

    Writes the unit vector e into ``direction``.

    Both are f = sqrt(J2) K(theta) - k.  In polar coordinates (rho = |s| = sqrt(2 J2), phi)
    of the deviatoric plane the Hessian of f is (K + K'') / (sqrt(2) rho) e_phi e_phi (the
    radial and mixed terms cancel), K'' = d^2 K / d theta^2, e_phi the unit deviatoric
    vector normal to s: e_phi = (1, 1, 1)/sqrt(3) x s/|s|.  K + K'' is sqrt(3) for von Mises,
    0 on Tresca's flat sides (K = cos theta) and A + 8 B sin(3 theta) on its rounded corners
    (K = A - B sin 3 theta, ``lode_factor``).  Not for Cam clay (returns 0).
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
        s3 = min(1.0, max(-1.0, -1.5 * SQRT3 * s0 * s1 * s2 / (J2 * math.sqrt(J2))))
        theta_t = params[P_YIELD + 2] * math.pi / 180.0
        if abs(s3) <= math.sin(3.0 * theta_t):
            return 0.0
        sign = 1.0 if s3 > 0 else -1.0
        B = sign * math.sin(theta_t) / (3.0 * math.cos(3.0 * theta_t))
        A = math.cos(theta_t) + B * sign * math.sin(3.0 * theta_t)
        curvature = A + 8.0 * B * s3
    return curvature / (math.sqrt(2.0) * rho)
