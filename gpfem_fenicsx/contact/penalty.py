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


FRICTIONLESS, COULOMB, ADHESION = 0, 1, 2


def tangential_update(law, slip_elastic_n, slip, depth, eps_n, eps_t, mu, adhesion,
                      pore_pressure=None):  # fmt: skip
    """Elasto-plastic tangential contact (return map on the nodal traction), per node.

    Tangential gap split g_T = g^e + g^s; trial traction on the soil t_tr = -eps_T (g^e_n + s)
    with s the step's slip of the soil node relative to the body along tau = (-n_y, n_x).
    Limit: Coulomb t_lim = mu sigma'_n with sigma'_n = max(eps_N d - pw, 0) (pw the pore
    pressure at the node, positive in compression; 0 for a total-stress soil), adhesion
    t_lim = alpha Su.  Stick if |t_tr| <= t_lim, else slip with t = -t_lim sign(g^e_n + s) and
    g^e = -t / eps_T (Wriggers 2002, sec 5.2).  Inactive nodes (d = 0) carry nothing and reset
    g^e.

    Returns (traction t, new elastic gap g^e, dt/ds, dt/dd, dt/dpw) per node.
    """
    trial = slip_elastic_n + slip
    t_tr = -eps_t * trial
    active = depth > 0.0
    zero = np.zeros_like(depth)
    if law == FRICTIONLESS:
        return zero, zero, zero, zero, zero
    pw = zero if pore_pressure is None else pore_pressure
    effective = eps_n * depth - pw
    limit = mu * np.maximum(effective, 0.0) if law == COULOMB else np.full_like(depth, adhesion)
    stick = np.abs(t_tr) <= limit
    sign = np.sign(trial)
    t = np.where(stick, t_tr, -limit * sign)
    dt_ds = np.where(stick, -eps_t, 0.0)
    sliding_coulomb = ~stick & (law == COULOMB) & (effective > 0.0)
    dt_dd = np.where(sliding_coulomb, -mu * eps_n * sign, 0.0)
    dt_dpw = np.where(sliding_coulomb, mu * sign, 0.0)
    t, dt_ds, dt_dd, dt_dpw = (np.where(active, a, 0.0) for a in (t, dt_ds, dt_dd, dt_dpw))
    g_e = np.where(active, -t / eps_t, 0.0)
    return t, g_e, dt_ds, dt_dd, dt_dpw
