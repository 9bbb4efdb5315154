"""Reduced tensor storage and the spectral decomposition used by every kernel.

Plane strain and axisymmetry share one block structure: a tensor has an in-plane 2x2 block
(indices 1, 2 = x/R, y/z) and an out-of-plane entry 33 (zz or hoop), with 13 = 23 = 0.

* symmetric tensors (b^e, tau) are stored as ``(11, 22, 12, 33)``;
* deformation gradients as ``(11, 12, 21, 22, 33)`` (row-major 2x2 block, then 33).

Kernels are written once in 3D principal form (three principal values and their
eigenprojections); the block structure makes the decomposition a closed-form 2x2 problem
plus the 33 entry, which is itself principal.  That is the reduction to plane strain and
axisymmetry; a 3D solver would only swap this module.
"""

import math

import numba
import numpy as np

SYM_COMPONENTS = ("11", "22", "12", "33")
GRAD_COMPONENTS = ("11", "12", "21", "22", "33")
IDENTITY_SYM = np.array([1.0, 1.0, 0.0, 1.0])


@numba.njit(cache=True, inline="always")
def eig_sym2(a11, a22, a12):
    """Eigenvalues x1 >= x2 and unit eigenvector (c, s) of x1 of a symmetric 2x2 matrix.

    x_{1,2} = m +- r with m = (a11 + a22)/2, r = sqrt(((a11 - a22)/2)^2 + a12^2), and the
    eigenvector angle theta = atan2(2 a12, a11 - a22)/2 (closed form; no iteration).
    """
    m = 0.5 * (a11 + a22)
    d = 0.5 * (a11 - a22)
    r = math.sqrt(d * d + a12 * a12)
    theta = 0.5 * math.atan2(a12, d)
    return m + r, m - r, math.cos(theta), math.sin(theta)


@numba.njit(cache=True, inline="always")
def log_divided_difference(x1, x2):
    """(ln x1 - ln x2) / (x1 - x2), with its limit 1/x at x1 = x2 (series for close roots)."""
    d = x1 - x2
    rel = d / x2
    if abs(rel) < 1.0e-5:
        return (1.0 - 0.5 * rel + rel * rel / 3.0) / x2
    return math.log1p(rel) / d


@numba.njit(cache=True, inline="always")
def push_forward(f, be_n, bt):
    """Trial elastic left Cauchy-Green tensor b_tr = f b_n f^T (reduced storage) into bt."""
    f11, f12, f21, f22, f33 = f[0], f[1], f[2], f[3], f[4]
    n11, n22, n12, n33 = be_n[0], be_n[1], be_n[2], be_n[3]
    g11 = f11 * n11 + f12 * n12
    g12 = f11 * n12 + f12 * n22
    g21 = f21 * n11 + f22 * n12
    g22 = f21 * n12 + f22 * n22
    bt[0] = g11 * f11 + g12 * f12
    bt[1] = g21 * f21 + g22 * f22
    bt[2] = g11 * f21 + g12 * f22
    bt[3] = f33 * f33 * n33


@numba.njit(cache=True, inline="always")
def from_principal(v1, v2, v3, c, s, out):
    """Symmetric tensor v1 n1 n1 + v2 n2 n2 + v3 e3 e3, n1 = (c, s), n2 = (-s, c), into out."""
    out[0] = v1 * c * c + v2 * s * s
    out[1] = v1 * s * s + v2 * c * c
    out[2] = (v1 - v2) * c * s
    out[3] = v3


@numba.njit(cache=True, inline="always")
def rotate_sym(a, c, s, out):
    """Out = Q a Q^T for the in-plane rotation Q = [[c, -s], [s, c]] (33 unchanged)."""
    a11, a22, a12 = a[0], a[1], a[2]
    out[0] = c * c * a11 - 2.0 * c * s * a12 + s * s * a22
    out[1] = s * s * a11 + 2.0 * c * s * a12 + c * c * a22
    out[2] = c * s * (a11 - a22) + (c * c - s * s) * a12
    out[3] = a[3]


@numba.njit(cache=True, inline="always")
def polar_rotation(f):
    """(cos, sin) of the rotation R of the polar decomposition f = R U of the 2x2 block.

    For det > 0, R is the rotation by phi = atan2(f21 - f12, f11 + f22) (then R^T f is
    symmetric positive definite).
    """
    phi = math.atan2(f[2] - f[1], f[0] + f[3])
    return math.cos(phi), math.sin(phi)


@numba.njit(cache=True)
def isotropic_tangent(f, be_n, x, c, s, D, spin_modulus, tangent):
    """D tau / d f (4 x 5) of tau = sum_i tau_i(eps) n_i (x) n_i with b = f b_n f^T.

    The derivative of an isotropic tensor function (Miehe 1998; de Souza Neto et al 2008,
    box A.6) chained with db = df b_n f^T + f b_n df^T:

        d tau = sum_ij D_ij (n_j . db n_j)/(2 x_j) E_i
                + (tau_1 - tau_2)/(x_1 - x_2) (E_1 db E_2 + E_2 db E_1),

    x the principal values of b (n1 = (c, s) in plane, 33 out of plane), D_ij = d tau_i /
    d eps_j, and (tau_1 - tau_2)/(x_1 - x_2) = spin_modulus (ln x1 - ln x2)/(2 (x1 - x2)) with
    spin_modulus = (tau_1 - tau_2)/(eps_1 - eps_2) given by the caller (its limit D11 - D12
    at coalescent roots), so coalescence needs no special case.
    """
    f11, f12, f21, f22, f33 = f[0], f[1], f[2], f[3], f[4]
    n11, n22, n12, n33 = be_n[0], be_n[1], be_n[2], be_n[3]
    g11 = f11 * n11 + f12 * n12
    g12 = f11 * n12 + f12 * n22
    g21 = f21 * n11 + f22 * n12
    g22 = f21 * n12 + f22 * n22
    E1_11, E1_22, E1_12 = c * c, s * s, c * s
    E2_11, E2_22, E2_12 = s * s, c * c, -c * s
    S11, S22, S12 = -2.0 * c * s, 2.0 * c * s, c * c - s * s
    spin = 0.5 * spin_modulus * log_divided_difference(x[0], x[1])
    for k in range(5):
        d11 = 1.0 if k == 0 else 0.0
        d12 = 1.0 if k == 1 else 0.0
        d21 = 1.0 if k == 2 else 0.0
        d22 = 1.0 if k == 3 else 0.0
        d33 = 1.0 if k == 4 else 0.0
        h11 = d11 * g11 + d12 * g12
        h12 = d11 * g21 + d12 * g22
        h21 = d21 * g11 + d22 * g12
        h22 = d21 * g21 + d22 * g22
        db11, db22, db12 = 2.0 * h11, 2.0 * h22, h12 + h21
        dx0 = (c * c * db11 + 2.0 * c * s * db12 + s * s * db22) / (2.0 * x[0])
        dx1 = (s * s * db11 - 2.0 * c * s * db12 + c * c * db22) / (2.0 * x[1])
        dx2 = 2.0 * f33 * d33 * n33 / (2.0 * x[2])
        dt1 = D[0, 0] * dx0 + D[0, 1] * dx1 + D[0, 2] * dx2
        dt2 = D[1, 0] * dx0 + D[1, 1] * dx1 + D[1, 2] * dx2
        dt3 = D[2, 0] * dx0 + D[2, 1] * dx1 + D[2, 2] * dx2
        q = -c * s * db11 + (c * c - s * s) * db12 + c * s * db22
        tangent[0, k] = dt1 * E1_11 + dt2 * E2_11 + spin * q * S11
        tangent[1, k] = dt1 * E1_22 + dt2 * E2_22 + spin * q * S22
        tangent[2, k] = dt1 * E1_12 + dt2 * E2_12 + spin * q * S12
        tangent[3, k] = dt3
