"""Irreducible displacement formulation ``u`` (P1 displacements), Updated Lagrangian.

Weak form on the last converged configuration Omega_n (mesh coordinates), after pulling the
current-configuration balance  int_{Omega_{n+1}} sigma : grad_x v da = ext  back by f:

    R(du; v) = int_{Omega_n} (j sigma) f^{-T} : grad3(v) R^a dV
             + sum_p int_{Gamma_n} p j f^{-T} N . v R^a dA          (follower pressure)

with j = det f, R^a = R in axisymmetry (the 2 pi is dropped) and 1 in plane strain
(de Souza Neto et al 2008, ch. 15; Nanson's formula for the pressure).  j sigma = tau / J_n
is the Kirchhoff stress relative to Omega_n, held at the Gauss points by the kernel.

Tangent (dolfinx-0.11 notes, "mixed forms"): the residual is linear in the kernel stress S, so
    J = d R / d du |_{S fixed} + int (dS/df : grad3(ddu)) f^{-T} : grad3(v) R^a dV,
UFL differentiating the explicit f^{-T} and the pressure term.
"""

from __future__ import annotations

import ufl

from .base import FieldSpec, KinematicHistory, Requirements
from .kinematics import deformation_gradient, grad3, grad_components, sym_tensor, tangent_action


class DisplacementFormulation:
    """The ``u`` formulation: unknown displacement increment, no auxiliary fields."""

    name = "u"
    requirements = Requirements(
        unknowns=(FieldSpec("displacement", (2,), 1),),
        kinematic_history=(KinematicHistory("volume_ratio", 1, (1.0,)),),
        quadrature_degree=1,
    )

    def __init__(self, scene):
        self.scene = scene
        du = scene.fields["displacement"]
        V = du.function_space
        v = ufl.TestFunction(V)
        ddu = ufl.TrialFunction(V)
        r = scene.radius
        weight = scene.volume_weight
        f = deformation_gradient(du, r)
        f_invT = ufl.inv(f).T
        S = sym_tensor(scene.quadrature["stress"])
        gv = grad3(v, r)

        internal = ufl.inner(S * f_invT, gv) * weight * scene.dx
        external = 0
        for boundary, pressure in scene.pressures.items():
            N = ufl.FacetNormal(scene.mesh)
            N3 = ufl.as_vector([N[0], N[1], 0])
            v3 = ufl.as_vector([v[0], v[1], 0])
            traction = pressure * ufl.det(f) * ufl.dot(f_invT, N3)
            external += ufl.dot(traction, v3) * weight * scene.ds(scene.boundary_ids[boundary])

        self.residual = internal + external
        material_part = (
            ufl.inner(tangent_action(scene.quadrature["tangent"], grad3(ddu, r)) * f_invT, gv)
            * weight
            * scene.dx
        )
        self.jacobian = ufl.derivative(self.residual, du, ddu) + material_part
        #: UFL input of the material kernel: the 5 components of f.
        self.kinematic_input = grad_components(f)
        #: UFL expression of det f (volume ratio of the increment).
        self.volume_increment = ufl.det(f)
