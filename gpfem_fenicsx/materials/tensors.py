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
