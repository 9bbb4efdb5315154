"""Stress invariants shared by the yield surfaces (numba).

Tension positive: mean m = tr(tau)/3, s = tau - m, J2 = s.s/2, J3 = s1 s2 s3, Lode angle
sin(3 theta) = -(3 sqrt(3)/2) J3 / J2^(3/2), so theta = +30 deg in triaxial compression (one
principal stress more compressive than the other two) and -30 in extension.
"""

import math

import numba

SQRT3 = math.sqrt(3.0)


@numba.njit(cache=True, inline="always")
def lode_sin3(s0, s1, s2, J2, grad3):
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
