"""Hencky (logarithmic-strain) isotropic hyperelasticity as a batched numba kernel.

Free energy psi = K/2 (tr eps)^2 + G |dev eps|^2 with eps = 1/2 ln b^e (Hencky strain), so
the Kirchhoff stress is coaxial with b^e (Simo 1998; de Souza Neto et al 2008, sec 14.2):

    tau = sum_i tau_i n_i (x) n_i,   tau_i = lambda (eps_1 + eps_2 + eps_3) + 2 G eps_i,

with eps_i = 1/2 ln x_i, x_i the principal values of b^e and lambda = K - 2G/3.

Updated Lagrangian use: the kinematic input is the incremental deformation gradient f
(from the last converged configuration), the history is b^e_n, and the trial state is
b^e = f b^e_n f^T.  For pure elasticity b^e = F F^T is the total left Cauchy-Green tensor.

Tangent: exact (analytic) d tau / d f, by the derivative of an isotropic tensor function
(Miehe 1998; de Souza Neto et al 2008, box A.6) chained with db = df b_n f^T + f b_n df^T:

    d tau = sum_ij (d tau_i/d x_j) (n_j . db n_j) E_i
            + (tau_1 - tau_2)/(x_1 - x_2) (E_1 db E_2 + E_2 db E_1)    (in-plane spin)

where d tau_i/d x_j = (lambda + 2 G delta_ij)/(2 x_j), and (tau_1 - tau_2)/(x_1 - x_2) =
G (ln x_1 - ln x_2)/(x_1 - x_2), which tends to G/x as the roots coalesce.
"""

import math

import numba
import numpy as np

from .tensors import eig_sym2, log_divided_difference


@numba.njit(cache=True)
def hencky_point(f, be_n, lam, G, stress, tangent, be_trial):
    """Update one Gauss point.  Returns False if det f <= 0 (inverted element)."""
    f11, f12, f21, f22, f33 = f[0], f[1], f[2], f[3], f[4]
    if (f11 * f22 - f12 * f21) * f33 <= 0.0:
        return False
    n11, n22, n12, n33 = be_n[0], be_n[1], be_n[2], be_n[3]
    # g = f b_n (2x2 block); b = g f^T
    g11 = f11 * n11 + f12 * n12
    g12 = f11 * n12 + f12 * n22
    g21 = f21 * n11 + f22 * n12
    g22 = f21 * n12 + f22 * n22
    b11 = g11 * f11 + g12 * f12
    b22 = g21 * f21 + g22 * f22
    b12 = g11 * f21 + g12 * f22
    b33 = f33 * f33 * n33
    be_trial[0], be_trial[1], be_trial[2], be_trial[3] = b11, b22, b12, b33

    x1, x2, c, s = eig_sym2(b11, b22, b12)
    if x2 <= 0.0 or b33 <= 0.0:
        return False
    x3 = b33
    e1, e2, e3 = 0.5 * math.log(x1), 0.5 * math.log(x2), 0.5 * math.log(x3)
    tr = e1 + e2 + e3
    t1 = lam * tr + 2.0 * G * e1
    t2 = lam * tr + 2.0 * G * e2
    t3 = lam * tr + 2.0 * G * e3
    # E1 = n1 n1^T with n1 = (c, s); E2 = 1 - E1 (in-plane)
    E1_11, E1_22, E1_12 = c * c, s * s, c * s
    E2_11, E2_22, E2_12 = s * s, c * c, -c * s
    stress[0] = t1 * E1_11 + t2 * E2_11
    stress[1] = t1 * E1_22 + t2 * E2_22
    stress[2] = t1 * E1_12 + t2 * E2_12
    stress[3] = t3

    xs = (x1, x2, x3)
    spin = G * log_divided_difference(x1, x2)
    for k in range(5):
        # df = unit perturbation of component k of (11, 12, 21, 22, 33)
        d11 = 1.0 if k == 0 else 0.0
        d12 = 1.0 if k == 1 else 0.0
        d21 = 1.0 if k == 2 else 0.0
        d22 = 1.0 if k == 3 else 0.0
        d33 = 1.0 if k == 4 else 0.0
        # db = df g^T + g df^T  (g = f b_n), in-plane; db33 = 2 f33 d33 n33
        h11 = d11 * g11 + d12 * g12
        h12 = d11 * g21 + d12 * g22
        h21 = d21 * g11 + d22 * g12
        h22 = d21 * g21 + d22 * g22
        db11 = 2.0 * h11
        db22 = 2.0 * h22
        db12 = h12 + h21
        db33 = 2.0 * f33 * d33 * n33
        # projections n_j . db n_j
        p1 = c * c * db11 + 2.0 * c * s * db12 + s * s * db22
        p2 = s * s * db11 - 2.0 * c * s * db12 + c * c * db22
        dx = (p1, p2, db33)
        dsum = 0.0
        for j in range(3):
            dsum += dx[j] / (2.0 * xs[j])
        dt1 = lam * dsum + G * dx[0] / xs[0]
        dt2 = lam * dsum + G * dx[1] / xs[1]
        dt3 = lam * dsum + G * dx[2] / xs[2]
        # off-diagonal part of db in the eigenbasis: q = n1 . db n2
        q = -c * s * db11 + (c * c - s * s) * db12 + c * s * db22
        # E1 db E2 + E2 db E1 = q (n1 n2^T + n2 n1^T), n2 = (-s, c)
        S11 = -2.0 * c * s
        S22 = 2.0 * c * s
        S12 = c * c - s * s
        tangent[0, k] = dt1 * E1_11 + dt2 * E2_11 + spin * q * S11
        tangent[1, k] = dt1 * E1_22 + dt2 * E2_22 + spin * q * S22
        tangent[2, k] = dt1 * E1_12 + dt2 * E2_12 + spin * q * S12
        tangent[3, k] = dt3
    return True


@numba.njit(cache=True)
def hencky_update(f, history_n, params, stress, tangent, history_trial):
    """Batched Hencky update over Gauss points.

    Args:
        f: (n, 5) incremental deformation gradients.
        history_n: (n, 4) converged b^e.
        params: (E, nu).
        stress: (n, 4) output Kirchhoff stress tau.
        tangent: (n, 4, 5) output d tau / d f.
        history_trial: (n, 4) output trial b^e.

    Returns:
        Number of points with det f <= 0 (their outputs are NaN).
    """
    E, nu = params[0], params[1]
    G = E / (2.0 * (1.0 + nu))
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    bad = 0
    for i in range(f.shape[0]):
        if not hencky_point(f[i], history_n[i], lam, G, stress[i], tangent[i], history_trial[i]):
            bad += 1
            stress[i, :] = np.nan
            tangent[i, :, :] = np.nan
    return bad
