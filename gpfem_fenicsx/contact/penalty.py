"""Nodal (lumped) penalty normal contact between soil boundary nodes and rigid bodies.

As in the original G-PFEM point rigid-contact conditions: each candidate node k with
tributary boundary measure A_k (length, times R in axisymmetry) and penetration d_k > 0
along the body's face normal n_k carries the contact force

    F_k = eps_N A_k d_k n_k          (sigma_n = eps_N g_N^-, pushing the soil out),

so the residual (internal - external) gets -F_k and the Jacobian the 2x2 block
eps_N A_k n_k (x) n_k (d d_k / d x_k = -n_k, piecewise constant normal: exact).  The active set
is re-detected at every residual evaluation (every Newton iterate).
"""

from __future__ import annotations

import numpy as np


def contact_forces(depth, normal, area, eps_n):
    """Nodal contact forces (n, 2) on the soil: eps_N A d n (zero where d = 0)."""
    return (eps_n * area * depth)[:, None] * normal


def contact_stiffness(depth, normal, area, eps_n):
    """2x2 Jacobian blocks (n, 2, 2) of the contact residual -F: eps_N A n (x) n if active."""
    active = (depth > 0.0).astype(float)
    return (eps_n * area * active)[:, None, None] * np.einsum("ni,nj->nij", normal, normal)
