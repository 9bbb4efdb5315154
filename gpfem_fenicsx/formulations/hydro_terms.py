"""UFL terms of the saturated (hydro-mechanical) formulations, Updated Lagrangian on Omega_n.

Sign convention (``case.schema.HydraulicsSpec``): tension-positive stresses, pore pressure pw
positive in compression, total stress sigma = sigma' - pw 1.  Incompressible grains, water
of bulk modulus K_w, Darcy flux relative to the solid w = -(k / gamma_w)(grad_x pw +
gamma_w e_y) (the gravity term when it is on).  Mass balance of the mixture per current
volume (the seed's third equation with the opposite sign of pw):

    div v + (n / K_w) d pw / dt + div w = 0.

Backward Euler over the step, multiplied by dt and pulled back to Omega_n (dv = j dV,
grad_x = f^-T grad_X), with the volume change of the step written exactly,
int_{t_n}^{t_{n+1}} div v dv dt = (j - 1) dV (``u-pw``, ``u-p'-pw``) or, with the mixed volume
ratio, (theta / theta_n - 1) dV (``u-J-pw``):

    R_w = M_c [ int q (dV_ratio - 1 + (n / K_w)(pw - pw_n) j) R^a dV
                + dt int (k / gamma_w) grad_x q . (grad_x pw + gamma_w e_y) j R^a dV
                + int tau_FPL grad q . grad (pw - pw_n) R^a dV ],

scaled by the constrained modulus M_c = K + 4 G / 3 of the reference state so that it has the
units of the momentum residual.  The Fluid Pressure Laplacian (FPL) coefficient of G-PFEM
(Monforte et al 2017) is tau_FPL = fpl max(0, h^2 / (6 M_c) - (k / gamma_w) dt / 2): it adds
a pressure-Laplacian "compressibility" where the step is too short for the mesh to resolve the
diffusion length (c_v dt < h^2 / 3) and switches itself off for long steps.  Its term is a
pressure increment, so a steady state is not changed.
"""

from __future__ import annotations

import ufl

from .kinematics import grad3


def in_plane_inverse_transpose(f):
    """The 2x2 block of f^-T: spatial gradient of a scalar, grad_x q = f^-T grad_X q."""
    block = ufl.as_matrix([[f[0, 0], f[0, 1]], [f[1, 0], f[1, 1]]])
    return ufl.inv(block).T


def pore_pressure_work(scene, f, v, pw):
    """-int_{Omega_n} j pw f^-T : grad3(v) R^a dV (the -pw 1 part of the total stress)."""
    j = ufl.det(f)
    return (
        -ufl.inner(j * pw * ufl.inv(f).T, grad3(v, scene.radius)) * scene.volume_weight * scene.dx
    )


def gravity_load(scene, f, v):
    """+int gamma_mix v_y j R^a dV: the mixture's weight (residual = internal - external).

    The unit weight follows the porosity, gamma_mix = n gamma_w + (1 - n) gamma_s with
    n = 1 - (1 - n_0) / J (J = J_n j), gamma_s the grains' unit weight from the initial
    saturated one, gamma_sat = n_0 gamma_w + (1 - n_0) gamma_s: the grains' weight is
    conserved as the soil compacts and water leaves.
    """
    flow = scene.flow
    if not flow.gravity:
        return 0
    n0 = flow.initial_porosity
    j = ufl.det(f)
    J = scene.history_functions["volume_ratio"][0] * j
    porosity = 1.0 - (1.0 - n0) / J
    grains = (flow.saturated_unit_weight - n0 * flow.water_unit_weight) / (1.0 - n0)
    weight = porosity * flow.water_unit_weight + (1.0 - porosity) * grains
    return weight * v[1] * j * scene.volume_weight * scene.dx


def mass_balance(scene, f, volume_ratio_of_step, pw, q):
    """R_w of the module docstring; ``volume_ratio_of_step`` is j or theta / theta_n."""
    flow = scene.flow
    K, G = scene.reference_moduli
    constrained = K + 4.0 * G / 3.0
    j = ufl.det(f)
    w = scene.volume_weight
    pw_n = scene.previous["pore_pressure"]
    # the storage term is integrated exactly (degree 2): J_n enters as a cell constant
    J_n = scene.cell_history("volume_ratio")[0]
    porosity = 1.0 - (1.0 - flow.initial_porosity) / J_n
    to_spatial = in_plane_inverse_transpose(f)
    grad_q = to_spatial * ufl.grad(q)
    gradient = to_spatial * ufl.grad(pw)
    if flow.gravity:
        gradient = gradient + flow.water_unit_weight * ufl.as_vector([0.0, 1.0])
    h = ufl.CellDiameter(scene.mesh)
    dt = flow.time_increment
    tau = flow.fpl * ufl.max_value(h**2 / (6.0 * constrained) - flow.mobility * dt / 2.0, 0.0)
    volume = q * (volume_ratio_of_step - 1.0) * w * scene.dx
    storage = q * porosity * flow.inverse_water_modulus * (pw - pw_n) * j * w * scene.dx_exact
    darcy = dt * flow.mobility * ufl.dot(grad_q, gradient) * j * w * scene.dx
    fpl = tau * ufl.dot(ufl.grad(q), ufl.grad(pw - pw_n)) * w * scene.dx
    return constrained * (volume + storage + darcy + fpl)
