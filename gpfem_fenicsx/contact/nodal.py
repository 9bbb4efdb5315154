"""Nodal penalty contact on a scene's soil boundary: the dolfinx side of ``penalty``.

Candidate nodes are all owned nodes on exterior facets (found from the mesh; a boundary that
can touch a body is not listed by hand).  Per step: current node positions at the step start,
tributary boundary lengths h_k (for eps_N = penalty E_ref / h_k) and measures A_k (times R in
axisymmetry) from two ``ds`` forms, and the bodies' offsets at the step's end.  Per Newton
iterate: positions X_k + du_k from the iterate, forces into the residual, 2x2 blocks into the
Jacobian (rows and columns of Dirichlet dofs are left to the boundary conditions).
"""

from __future__ import annotations

from gpfem_fenicsx.compat import PETSc, dolfinx

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem

from gpfem_fenicsx.case.expressions import CompiledExpression, namespace

from .penalty import contact_forces, contact_stiffness
from .rigid_body import ConvexPart, RigidBody


class NodalContact:
    """Penalty contact of the scene's boundary nodes with the case's rigid bodies."""

    def __init__(self, scene, spec, reference_modulus: float):
        self.scene = scene
        self.penalty = float(spec.penalty)
        self.modulus = float(reference_modulus)
        names = namespace(scene.case)
        self.bodies = []
        self._motion = []
        for i, b in enumerate(spec.bodies):
            parts = tuple(ConvexPart(np.reshape(np.asarray(p, float), (-1, 2))) for p in b.parts)
            self.bodies.append(RigidBody(b.name, parts))
            self._motion.append(tuple(
                CompiledExpression(f"contact.bodies.{i}.displacement_{c}",
                                   getattr(b, f"displacement_{c}"), names, ("t",))
                for c in ("x", "y")
            ))  # fmt: skip
        V = scene.spaces["displacement"]
        mesh = scene.mesh
        fdim = mesh.topology.dim - 1
        mesh.topology.create_connectivity(fdim, mesh.topology.dim)
        facets = dolfinx.mesh.exterior_facet_indices(mesh.topology)
        nodes = fem.locate_dofs_topological(V, fdim, facets)
        self.nodes = np.asarray(nodes[nodes < V.dofmap.index_map.size_local], dtype=np.int64)
        to_solution = scene.dof_maps["displacement"]
        self.rows = np.stack([to_solution[2 * self.nodes], to_solution[2 * self.nodes + 1]], 1)
        constrained = np.zeros(scene.solution.x.array.size, dtype=bool)
        for bc in scene.bcs:
            constrained[np.asarray(bc.dof_indices()[0])] = True
        self.free = ~constrained[self.rows]  # (n, 2)
        v = ufl.TestFunction(V)
        self._length_form = fem.form(v[0] * scene.ds)
        self._area_form = fem.form(v[0] * scene.volume_weight * scene.ds)
        self.offsets = [np.zeros(2) for _ in self.bodies]
        self.begin_step(0.0)

    def _nodal(self, form) -> np.ndarray:
        vec = fem_petsc.assemble_vector(form)
        vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        values = vec.array_r.reshape(-1, 2)[self.nodes, 0].copy()
        vec.destroy()
        return values

    def begin_step(self, t_new: float) -> None:
        """Positions, lengths and areas on the current mesh; body offsets at t_new."""
        V = self.scene.spaces["displacement"]
        self.positions = V.tabulate_dof_coordinates()[self.nodes, :2].copy()
        self.length = self._nodal(self._length_form)
        self.area = self._nodal(self._area_form)
        self.eps = self.penalty * self.modulus / np.maximum(self.length, 1e-300)
        self.offsets = [np.array([float(mx(t=t_new)), float(my(t=t_new))])
                        for mx, my in self._motion]  # fmt: skip

    def _state(self, x_local: np.ndarray):
        current = self.positions + np.stack([x_local[self.rows[:, 0]], x_local[self.rows[:, 1]]], 1)
        return [
            body.penetration(current, offset) for body, offset in zip(self.bodies, self.offsets)
        ]

    def add_residual(self, x_local: np.ndarray, b_local: np.ndarray) -> None:
        """B -= F (the residual is internal - external) at the candidate nodes."""
        for depth, normal in self._state(x_local):
            force = contact_forces(depth, normal, self.area, self.eps)
            np.subtract.at(b_local, self.rows[:, 0], force[:, 0])
            np.subtract.at(b_local, self.rows[:, 1], force[:, 1])

    def add_jacobian(self, A, x_local: np.ndarray) -> None:
        """Add the 2x2 nodal blocks (Dirichlet rows/columns masked) and re-assemble A."""
        for depth, normal in self._state(x_local):
            active = depth > 0.0
            if not np.any(active):
                continue
            K = contact_stiffness(depth[active], normal[active], self.area[active],
                                  self.eps[active])  # fmt: skip
            mask = self.free[active]
            K = K * mask[:, :, None] * mask[:, None, :]
            rows = self.rows[active].astype(PETSc.IntType)
            A.setValuesLocalRCV(rows, rows, K.reshape(-1, 4), addv=PETSc.InsertMode.ADD_VALUES)
        A.assemble()

    def body_forces(self, x_local: np.ndarray) -> dict[str, np.ndarray]:
        """Force the body applies to the soil, sum over this rank's nodes (N/m or N/rad)."""
        out = {}
        for body, (depth, normal) in zip(self.bodies, self._state(x_local)):
            out[body.name] = contact_forces(depth, normal, self.area, self.eps).sum(axis=0)
        return out
