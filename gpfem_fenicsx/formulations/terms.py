"""Reusable UFL terms of the one-phase formulations (Updated Lagrangian on Omega_n).

Every formulation writes its residual as R(w; S) = R_S(S) + R_rest(w), linear in the kernel
stress S = tau / J_n (a quadrature Function), and its kinematic input Kin(w) (f, or the
modified f_check of the u-J forms).  The Jacobian is then (dolfinx-0.11 notes, "mixed forms")

    J = dR/dw |_{S fixed} + R_S(A : dKin/dw),     A = d tau / d Kin / J_n (quadrature),

so UFL carries the chain rule through f_check and the dev / mean split; no hand-derived
tangent.  Measures carry the axisymmetric weight R (2 pi dropped).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import ufl
import ufl.algorithms

from .kinematics import grad3, grad_components, sym_tensor, tangent_action


def internal_work(first_piola, v, scene):
    """int_{Omega_n} P : grad3(v) R^a dV for a Piola-type stress P = (j sigma) f^{-T}."""
    return ufl.inner(first_piola, grad3(v, scene.radius)) * scene.volume_weight * scene.dx


def follower_pressure(scene, f, v):
    """Boundary loads on the current boundary Gamma_{n+1}, pulled back by Nanson's formula.

    Pressures (normal, follow the surface): sum_p int_{Gamma_n} p j f^{-T} N . v R^a dA.
    Tractions t of fixed direction per unit current area:
    -sum_t int_{Gamma_n} t . v j |f^{-T} N| R^a dA  (residual sign: internal - external).
    A pressure with ``fade_below`` is weighted by its ramp in the current height (the mesh's,
    the step's start).
    """
    external = 0
    f_invT = ufl.inv(f).T
    N = ufl.FacetNormal(scene.mesh)
    N3 = ufl.as_vector([N[0], N[1], 0])
    v3 = ufl.as_vector([v[0], v[1], 0])
    for boundary, pressure in scene.pressures.items():
        if boundary in scene.pressure_weights:  # a surcharge limited to the free surface
            pressure = pressure * scene.pressure_weights[boundary]
        traction = pressure * ufl.det(f) * ufl.dot(f_invT, N3)
        ds = scene.ds(scene.boundary_ids[boundary])
        external += ufl.dot(traction, v3) * scene.volume_weight * ds
    for boundary, traction in scene.tractions.items():
        normal = ufl.dot(f_invT, N3)
        area_ratio = ufl.det(f) * ufl.sqrt(ufl.dot(normal, normal))
        ds = scene.ds(scene.boundary_ids[boundary])
        external -= ufl.dot(traction, v) * area_ratio * scene.volume_weight * ds
    return external


def pressure_projection(p, q, coefficient, scene):
    """Polynomial Pressure Projection (Bochev, Dohrmann & Gunzburger 2006).

    The term is  coefficient * int (q - q_check)(p - p_check) R_c dV,  q_check the cell mean.
    For P1 on an affine cell the mean is the centroid value, so p - p_check =
    grad p . (x - x_c) exactly and the term is one degree-2 integral of
    (grad q . (x - x_c)) (grad p . (x - x_c)), x_c the cell centroid (a DG0 field of the scene).
    In axisymmetry the weight is the centroid radius R_c (a cell constant), which keeps the
    term positive semi-definite and zero for cell-wise constants.

    (Written as int p q dx_2 - int p q dx_0 the term is the same in exact arithmetic, but
    FFCx 0.11 merged the two identical integrands of different rules in some forms and
    dropped the term from the residual while keeping it in the Jacobian.)
    """
    weight = scene.cell_radius if scene.axisymmetric else 1.0
    offset = ufl.SpatialCoordinate(scene.mesh) - scene.cell_centroid
    fluctuation_p = ufl.dot(ufl.grad(p), offset)
    fluctuation_q = ufl.dot(ufl.grad(q), offset)
    return coefficient * weight * fluctuation_p * fluctuation_q * scene.dx_exact


def volume_equation(scene, e, q, volume_ratio):
    """The u-J constraint int q (theta - J) R^a dV + (alpha_s K / G) PPP(e, q), theta = 1 + e.

    Sign and coefficient make it the u-p pressure equation in the small-strain elastic limit.
    """
    K, G = scene.reference_moduli
    theta = 1.0 + e
    return (q * (theta - volume_ratio) * scene.volume_weight * scene.dx
            + pressure_projection(e, q, scene.case.stabilization * K / G, scene))  # fmt: skip


def pressure_equation(scene, p, q):
    """The p-dependent part of the u-p pressure row: int q p / K R^a dV + (alpha_s / G) PPP."""
    K, G = scene.reference_moduli
    return (q * p / K * scene.volume_weight * scene.dx
            + pressure_projection(p, q, scene.case.stabilization / G, scene))  # fmt: skip


def mixed_forms(scene, stress_part: Callable, rest, kinematics):
    """Return (residual, jacobian) of R = stress_part(S) + rest, S the kernel stress.

    ``kinematics`` is the 3x3 UFL tensor whose components feed the kernel.
    """
    S = sym_tensor(scene.quadrature["stress"])
    residual = stress_part(S) + rest
    dkin = ufl.derivative(kinematics, scene.solution, scene.trial)
    dS = tangent_action(scene.quadrature["tangent"], dkin)
    jacobian = ufl.derivative(residual, scene.solution, scene.trial) + stress_part(dS)
    return residual, jacobian


def deviator(A):
    """dev(A) = A - tr(A)/3 1 (3x3)."""
    return A - ufl.tr(A) / 3.0 * ufl.Identity(3)


@dataclass
class FormParts:
    """The pieces of a formulation before assembly (so that others can extend them).

    ``stress_part(S)`` is the part linear in the kernel stress, ``rest`` everything else,
    ``kinematics`` the 3x3 tensor the kernel sees, ``volume_change`` the step's volume ratio
    dv / dV_n of the mass balance (det f, or theta / theta_n for the u-J forms), ``f`` the
    incremental deformation gradient.
    """

    f: object
    stress_part: Callable
    rest: object
    kinematics: object
    history_update: dict
    cauchy_divisor: str
    volume_change: object


def check_quadrature_rules(form, degree: int) -> None:
    """Refuse a quadrature-element coefficient inside an integral of another degree.

    FFCx evaluates every term of an integral group at the points of its quadrature
    coefficients: the other terms of a degree-2 integral would silently be integrated at the
    one-point rule (the PPP term vanishes at the centroid).
    """
    for integral in form.integrals():
        rule = integral.metadata().get("quadrature_degree")
        if rule is None or rule == degree:
            continue
        for coefficient in ufl.algorithms.extract_coefficients(integral.integrand()):
            if getattr(coefficient.ufl_element(), "has_custom_quadrature", False):
                raise ValueError(
                    f"quadrature Function '{coefficient}' in a degree-{rule} integral (its "
                    f"rule is degree {degree}): use the scene's cell_history instead"
                )


def finish(formulation, scene, parts: FormParts) -> None:
    """Set residual, Jacobian, kernel input and history updates of a formulation object."""
    formulation.scene = scene
    formulation.residual, formulation.jacobian = mixed_forms(
        scene, parts.stress_part, parts.rest, parts.kinematics
    )
    check_quadrature_rules(formulation.residual, scene.quadrature_degree)
    check_quadrature_rules(formulation.jacobian, scene.quadrature_degree)
    formulation.kinematic_input = grad_components(parts.kinematics)
    formulation.history_update = parts.history_update
    formulation.cauchy_divisor = parts.cauchy_divisor
