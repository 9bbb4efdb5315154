"""Reusable UFL kinematics for plane strain and axisymmetry (Updated Lagrangian).

The reference configuration of a step is the last converged one (the mesh); the unknown is
the displacement increment du.  Tensors are 3x3 so that one set of terms serves both
analyses: in axisymmetry (x = R, y = z) the 33 entry is the hoop component u_R / R, in
plane strain it is zero.
"""

from __future__ import annotations

import ufl


def grad3(w, radius):
    """3x3 gradient of a 2-vector field; ``radius`` is R (axisymmetric) or None (plane strain).

    grad3(w) = [[w1,1, w1,2, 0], [w2,1, w2,2, 0], [0, 0, w1/R or 0]].
    """
    g = ufl.grad(w)
    hoop = w[0] / radius if radius is not None else 0
    return ufl.as_matrix([[g[0, 0], g[0, 1], 0], [g[1, 0], g[1, 1], 0], [0, 0, hoop]])


def deformation_gradient(du, radius):
    """Incremental deformation gradient f = 1 + grad3(du) from the last converged state."""
    return ufl.Identity(3) + grad3(du, radius)


def grad_components(A):
    """The 5 non-zero entries (11, 12, 21, 22, 33) of a block 3x3 tensor, as a UFL vector."""
    return ufl.as_vector([A[0, 0], A[0, 1], A[1, 0], A[1, 1], A[2, 2]])


def sym_tensor(s):
    """3x3 symmetric tensor from the reduced storage (11, 22, 12, 33)."""
    return ufl.as_matrix([[s[0], s[2], 0], [s[2], s[1], 0], [0, 0, s[3]]])


def tangent_action(tangent, dA):
    """D tau = (d tau / d f) : dA for a (4, 5) tangent and a block 3x3 increment dA."""
    dvec = grad_components(dA)
    return sym_tensor(
        ufl.as_vector([sum(tangent[i, k] * dvec[k] for k in range(5)) for i in range(4)])
    )
