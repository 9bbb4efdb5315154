"""Hencky elasticity in principal log strains and the J2 / Tresca yield surfaces (numba).

Principal form, written once: elastic log strains eps_i (i = 1..3), Kirchhoff principal
stresses tau_i = lambda (eps_1 + eps_2 + eps_3) + 2 G eps_i, elastic modulus
D_ij = d tau_i / d eps_j = lambda + 2 G delta_ij.

Invariants (tension positive): p = tr(tau)/3, s = tau - p, J2 = s.s/2, J3 = s1 s2 s3,
Lode angle sin(3 theta) = -(3 sqrt(3)/2) J3 / J2^(3/2), theta in [-30, 30] degrees.

* von Mises: f = sqrt(3 J2) - sqrt(3) (Su + H kappa).
* Tresca: f = sqrt(J2) K(theta) - (Su + H kappa) with K = cos(theta) (then sqrt(J2) cos(theta)
  = (tau_max - tau_min)/2).  The corners at theta = +-30 deg are rounded as in Sloan & Booker
  (1986) / Abbo & Sloan (1995): for |theta| > theta_T, K = A - B sin(3 theta), with A, B such
  that K and dK/dtheta are continuous at theta_T (B = sign(theta) sin(theta_T)/(3 cos(3 theta_T)),
  A = cos(theta_T) + B sin(3 theta_T)).  The surface is then C1 everywhere and the gradient
  never divides by cos(3 theta).  In plane-strain plastic flow theta = 0 and the rounding has
  no effect; at the triaxial corners the strength changes by (cos 30 / K(30) - 1), 0.03 % for
  the default theta_T = 29.8 deg.

kappa is the accumulated plastic multiplier (for von Mises the equivalent plastic strain),
H = dSu/dkappa (linear hardening, 0 for perfect plasticity).  Associated flow m = df/dtau.
"""

import math

import numba

VON_MISES = 1
TRESCA = 2
SQRT3 = math.sqrt(3.0)


@numba.njit(cache=True, inline="always")
def hencky_principal_stress(eps, lam, G, tau):
    """tau_i = lam (eps_1 + eps_2 + eps_3) + 2 G eps_i."""
    tr = eps[0] + eps[1] + eps[2]
    for i in range(3):
        tau[i] = lam * tr + 2.0 * G * eps[i]


@numba.njit(cache=True, inline="always")
def hencky_apply_modulus(lam, G, v, out):
    """Write out = D v with D_ij = lam + 2 G delta_ij."""
    tr = v[0] + v[1] + v[2]
    for i in range(3):
        out[i] = lam * tr + 2.0 * G * v[i]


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
def yield_function(model, tau, kappa, Su, H, theta_t, grad):
    """f(tau, kappa); writes df/dtau into ``grad``; returns (f, -df/dkappa)."""
    p = (tau[0] + tau[1] + tau[2]) / 3.0
    s0, s1, s2 = tau[0] - p, tau[1] - p, tau[2] - p
    J2 = 0.5 * (s0 * s0 + s1 * s1 + s2 * s2)
    q = math.sqrt(J2)
    if model == VON_MISES:
        f = SQRT3 * q - SQRT3 * (Su + H * kappa)
        if q > 0.0:
            c = SQRT3 / (2.0 * q)
            grad[0], grad[1], grad[2] = c * s0, c * s1, c * s2
        else:
            grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0
        return f, SQRT3 * H
    # Tresca, rounded corners
    if q <= 0.0:
        grad[0], grad[1], grad[2] = 0.0, 0.0, 0.0
        return -(Su + H * kappa), H
    J3 = s0 * s1 * s2
    s3 = -1.5 * SQRT3 * J3 / (J2 * q)
    s3 = min(1.0, max(-1.0, s3))
    K, dK = lode_factor(s3, theta_t)
    f = q * K - (Su + H * kappa)
    # d sqrt(J2)/d tau_i = s_i/(2q); dJ3/dtau_i = s_j s_k - (2/3) J2 (deviatoric part of s^2)
    dJ3_0 = s0 * s0 - 2.0 * J2 / 3.0
    dJ3_1 = s1 * s1 - 2.0 * J2 / 3.0
    dJ3_2 = s2 * s2 - 2.0 * J2 / 3.0
    # d s3/d tau = -(3 sqrt3/2) [dJ3 / J2^(3/2) - (3/2) J3 J2^(-5/2) dJ2], dJ2 = s
    c1 = -1.5 * SQRT3 / (J2 * q)
    c2 = 1.5 * J3 / J2
    grad[0] = K * s0 / (2.0 * q) + q * dK * c1 * (dJ3_0 - c2 * s0)
    grad[1] = K * s1 / (2.0 * q) + q * dK * c1 * (dJ3_1 - c2 * s1)
    grad[2] = K * s2 / (2.0 * q) + q * dK * c1 * (dJ3_2 - c2 * s2)
    return f, H
