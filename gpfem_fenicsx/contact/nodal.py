"""Nodal penalty contact on a scene's soil boundary: the dolfinx side of ``penalty``.

Candidate nodes are all owned nodes on exterior facets (found from the mesh; a boundary that
can touch a body is not listed by hand).  Per step: current node positions at the step start,
tributary boundary lengths h_k (for eps_N = penalty E_ref / h_k) and the nodal area vectors
a_k = int phi_k N R^a ds (N the soil's outward normal) from two ``ds`` forms, and the bodies'
offsets at the step's end.  The contact area of node k against a body face of normal n_k is
A_k = max(0, -a_k . n_k): the tributary length of the facets that face the body, so that a
block corner does not count half of its side facet.  Per Newton
iterate: positions X_k + du_k from the iterate, forces into the residual, 2x2 blocks into the
Jacobian (rows and columns of Dirichlet dofs are left to the boundary conditions).

The bodies' geometry and motion are a ``bodies.BodySet``; a converged step's contact state
is a ``report.ContactReport``, made once and read by the output and by ``commit``.
"""

from __future__ import annotations

from dataclasses import dataclass

from gpfem_fenicsx.compat import PETSc, dolfinx

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem

from gpfem_fenicsx.case.expressions import namespace

from .bodies import BodySet
from .penalty import (
    ADHESION,
    COULOMB,
    FRICTIONLESS,
    contact_forces,
    contact_stiffness,
    tangential_update,
)  # fmt: skip
from .report import BodyContact, ContactReport
from .rigid_body import plane_depth

_LAWS = {"frictionless": FRICTIONLESS, "coulomb": COULOMB, "adhesion": ADHESION}


@dataclass(frozen=True)
class _Evaluation:
    """The penalty state at one iterate, per body (``NodalContact.evaluate``)."""

    current: np.ndarray  # (n, 2) node positions
    depth: tuple[np.ndarray, ...]  # (n,) penetration
    force: tuple[np.ndarray, ...]  # (n, 2) force on the soil
    stiffness: tuple[np.ndarray, ...]  # (n, 2, 2) dR/du = -dF/du
    pw_coupling: tuple[np.ndarray, ...]  # (n, 2) dR/dpw = -dF/dpw
    tangential: tuple[np.ndarray, ...]  # (n,) t
    elastic_slip: tuple[np.ndarray, ...]  # (n,) trial g^e


class NodalContact:
    """Penalty contact of the scene's boundary nodes with the case's rigid bodies."""

    def __init__(self, scene, spec, reference_modulus: float, compiler):
        """``compiler``: the run's ``compiled_forms.FormCompiler``."""
        self.scene = scene
        self.penalty = float(spec.penalty)
        self.modulus = float(reference_modulus)
        #: the bodies' geometry and motion (the remesher's ``particles.bodies.Bodies``)
        self.bodies = BodySet(spec.bodies, namespace(scene.case))
        Su = getattr(scene.case.material, "Su", 0.0)
        self._friction = [(_LAWS[b.friction], np.tan(np.radians(b.friction_angle)),
                           b.adhesion_factor * Su, b.tangential_penalty)
                          for b in spec.bodies]  # fmt: skip
        V = scene.spaces["displacement"]
        mesh = scene.mesh
        fdim = mesh.topology.dim - 1
        mesh.topology.create_connectivity(fdim, mesh.topology.dim)
        facets = dolfinx.mesh.exterior_facet_indices(mesh.topology)
        nodes = fem.locate_dofs_topological(V, fdim, facets)
        self.nodes = np.asarray(nodes[nodes < V.dofmap.index_map.size_local], dtype=np.int64)
        to_solution = scene.dof_maps["displacement"]
        self.rows = np.stack([to_solution[2 * self.nodes], to_solution[2 * self.nodes + 1]], 1)
        owned = np.arange(V.dofmap.index_map.size_local, dtype=np.int64)
        #: solution rows of every owned node, boundary or not (``deepest`` in the report)
        self._all_rows = np.stack([to_solution[2 * owned], to_solution[2 * owned + 1]], 1)
        constrained = np.zeros(scene.solution.x.array.size, dtype=bool)
        for bc in scene.bcs:
            constrained[np.asarray(bc.dof_indices()[0])] = True
        self.free = ~constrained[self.rows]  # (n, 2)
        #: solution index of the pore pressure at each node (effective-stress Coulomb)
        self.pw_rows = None
        if scene.flow is not None:
            pw_blocks = scene.node_blocks("pore_pressure")[scene.dof_nodes("displacement")[
                self.nodes]]
            self.pw_rows = scene.dof_maps["pore_pressure"][pw_blocks]
            self.pw_free = ~constrained[self.pw_rows]
        v = ufl.TestFunction(V)
        self._length_form = compiler.form("contact.length", v[0] * scene.ds)
        normal = ufl.FacetNormal(mesh)
        self._area_form = compiler.form("contact.area",
                                        ufl.dot(v, normal) * scene.volume_weight * scene.ds)
        #: converged elastic tangential gap g^e of each node against each body (history)
        self.slip_elastic = [np.zeros(self.nodes.size) for _ in self.bodies.bodies]
        #: the report of the last converged step (None before the first)
        self.last_report: ContactReport | None = None
        self.begin_step(0.0)
        self.bodies.commit()
        self._freeze_planes()

    def _nodal(self, form) -> np.ndarray:
        vec = fem_petsc.assemble_vector(form)
        vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        values = vec.array_r.reshape(-1, 2)[self.nodes].copy()
        vec.destroy()
        return values

    def begin_step(self, t_new: float) -> None:
        """Positions, lengths and areas on the current mesh; body offsets at t_new."""
        V = self.scene.spaces["displacement"]
        coords = V.tabulate_dof_coordinates()
        self.positions = coords[self.nodes, :2].copy()
        #: step-start positions of every owned node (``deepest`` in the report)
        self._all_positions = coords[: self._all_rows.shape[0], :2].copy()
        self.length = self._nodal(self._length_form)[:, 0]
        self.area_vector = self._nodal(self._area_form)
        self.eps = self.penalty * self.modulus / np.maximum(self.length, 1e-300)
        self.bodies.move_to(t_new)
        self._freeze_planes()

    def _freeze_planes(self) -> None:
        """Entry planes of the step: from the step-start positions and body offsets."""
        self.planes = [body.entry_planes(self.positions, offset)
                       for body, offset in zip(self.bodies.bodies,
                                               self.bodies.previous_offsets)]  # fmt: skip

    def continue_from(self, previous: NodalContact, slips: list[np.ndarray] | None) -> None:
        """Take over the body positions of the last converged step (after a remesh).

        ``slips``: per body, the transferred elastic slip of this object's nodes.
        """
        self._take_over(previous.bodies.previous_offsets, previous.bodies.offsets, slips)

    def restore_positions(self, offsets, slips: list[np.ndarray]) -> None:
        """Body offsets of the last converged step and the nodes' elastic slips (a resume)."""
        self._take_over(offsets, offsets, slips)

    def _take_over(self, previous_offsets, offsets, slips: list[np.ndarray] | None) -> None:
        """Set the body positions (start of step, current) and the nodes' elastic slips."""
        self.bodies.take_over(previous_offsets, offsets)
        if slips is not None:
            self.slip_elastic = [np.asarray(s, dtype=float).copy() for s in slips]
        self._freeze_planes()

    # ------------------------------------------------------------ fixed active set
    #: per body, the nodes held active during a Newton solve (``contact.active_set = fixed``)
    fixed_set = None

    def _signed_depth(self, k: int, current: np.ndarray):
        """Signed depth (v - y) . n (negative outside) and normal n of the first part's plane."""
        plane = self.planes[k][0]
        return plane_depth(current, self.bodies.offsets[k], plane), plane[0]

    #: with ``growing``, nodes that penetrate at an iterate join the held set at once
    growing = False

    def _current(self, x_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(step increment du, current position) of each candidate node at an iterate."""
        du = np.stack([x_local[self.rows[:, 0]], x_local[self.rows[:, 1]]], 1)
        return du, self.positions + du

    def freeze_active_set(self, x_local: np.ndarray, growing: bool = False) -> None:
        """Hold the nodes that penetrate at x as the active set of the next solve."""
        self.fixed_set = None
        self.growing = False
        self.fixed_set = [d > 0.0 for d in self.evaluate(x_local).depth]
        self.growing = growing

    def update_active_set(self, x_local: np.ndarray) -> int:
        """Correct the frozen set after a solve; returns the changes on this rank.

        Held nodes now outside (in tension) are released, free nodes now inside are added,
        and so are free nodes whose path through the step crossed the body (a node released
        and then carried through a thin tool by its neighbours ends outside it: tunnelling);
        0 changes means the solution satisfies the contact conditions exactly.
        """
        _, current = self._current(x_local)
        bodies = self.bodies
        changes = 0
        for k, body in enumerate(bodies.bodies):
            signed, _ = self._signed_depth(k, current)
            depth, _ = body.penetration(current, bodies.offsets[k], self.planes[k])
            crossed = body.swept(self.positions, current, bodies.previous_offsets[k],
                                 bodies.offsets[k])  # fmt: skip
            new = np.where(self.fixed_set[k], signed > 0.0, (depth > 0.0) | crossed)
            changes += int(np.count_nonzero(new != self.fixed_set[k]))
            self.fixed_set[k] = new
        return changes

    def release_active_set(self) -> None:
        """Back to the active set detected at every evaluation."""
        self.fixed_set = None
        self.growing = False

    def evaluate(self, x_local: np.ndarray, grow: bool = False) -> _Evaluation:
        """Per body: depth, forces on the soil and their derivatives at an iterate.

        A frozen active set is read, not changed, unless ``grow`` (a Newton iterate's
        residual or Jacobian with ``growing``): the nodes penetrating at this iterate then
        join it.  The report of a converged step never grows it.

        F = A (eps_N d n + t tau) with t from ``tangential_update``; d depends on u through
        -n, the slip s = (du - d offset) . tau through tau = (-n_y, n_x).  dR/du = -dF/du:
        normal block eps_N A n n, tangential -A dt/ds tau tau + A dt/dd tau n; dR/dpw is
        non-zero only for effective-stress Coulomb friction.
        """
        du, current = self._current(x_local)
        pw = None if self.pw_rows is None else x_local[self.pw_rows]
        bodies = self.bodies
        out = {key: [] for key in ("depth", "force", "stiffness", "pw_coupling", "tangential",
                                   "elastic_slip")}  # fmt: skip
        for k, (body, offset) in enumerate(zip(bodies.bodies, bodies.offsets)):
            depth, n = body.penetration(current, offset, self.planes[k])
            if self.fixed_set is not None:  # the step's frozen active set (signed depth)
                if grow and self.growing:
                    self.fixed_set[k] |= depth > 0.0
                signed, n = self._signed_depth(k, current)
                depth = np.where(self.fixed_set[k], signed, 0.0)
            area = np.maximum(-np.einsum("ni,ni->n", self.area_vector, n), 0.0)
            depth = np.where(area > 0.0, depth, 0.0)  # a node facing away cannot touch
            tau = np.stack([-n[:, 1], n[:, 0]], 1)
            law, mu, adhesion, ratio = self._friction[k]
            slip = np.einsum("ni,ni->n", du - (offset - bodies.previous_offsets[k]), tau)
            t, g_e, dt_ds, dt_dd, dt_dpw = tangential_update(
                law, self.slip_elastic[k], slip, depth, self.eps, ratio * self.eps, mu, adhesion,
                pw,
            )  # fmt: skip
            force = contact_forces(depth, n, area, self.eps) + (area * t)[:, None] * tau
            K = contact_stiffness(depth, n, area, self.eps)
            if self.fixed_set is not None:  # the frozen set is active whatever the sign of d
                on = (self.fixed_set[k] & (area > 0.0)).astype(float)
                K = (self.eps * area * on)[:, None, None] * np.einsum("ni,nj->nij", n, n)
            K -= (area * dt_ds)[:, None, None] * np.einsum("ni,nj->nij", tau, tau)
            K += (area * dt_dd)[:, None, None] * np.einsum("ni,nj->nij", tau, n)
            for key, value in (("depth", depth), ("force", force), ("stiffness", K),
                               ("pw_coupling", -(area * dt_dpw)[:, None] * tau),
                               ("tangential", t), ("elastic_slip", g_e)):  # fmt: skip
                out[key].append(value)
        return _Evaluation(current, **{key: tuple(v) for key, v in out.items()})

    def add_residual(self, x_local: np.ndarray, b_local: np.ndarray) -> None:
        """B -= F (the residual is internal - external) at the candidate nodes."""
        for force in self.evaluate(x_local, grow=True).force:
            np.subtract.at(b_local, self.rows[:, 0], force[:, 0])
            np.subtract.at(b_local, self.rows[:, 1], force[:, 1])

    def add_jacobian(self, A, x_local: np.ndarray) -> None:
        """Add the 2x2 nodal blocks (Dirichlet rows/columns masked) and re-assemble A."""
        evaluation = self.evaluate(x_local, grow=True)
        for k, (depth, K, K_pw) in enumerate(zip(evaluation.depth, evaluation.stiffness,
                                                 evaluation.pw_coupling)):  # fmt: skip
            active = depth > 0.0 if self.fixed_set is None else self.fixed_set[k]
            if not np.any(active):
                continue
            mask = self.free[active]
            K = K[active] * mask[:, :, None] * mask[:, None, :]
            rows = self.rows[active].astype(PETSc.IntType)
            A.setValuesLocalRCV(rows, rows, K.reshape(-1, 4), addv=PETSc.InsertMode.ADD_VALUES)
            coupled = active & np.any(K_pw != 0.0, axis=1)
            if self.pw_rows is not None and np.any(coupled):
                block = K_pw[coupled] * self.free[coupled] * self.pw_free[coupled, None]
                cols = self.pw_rows[coupled].astype(PETSc.IntType)[:, None]
                rows = self.rows[coupled].astype(PETSc.IntType)
                add = PETSc.InsertMode.ADD_VALUES
                A.setValuesLocalRCV(rows, cols, block.reshape(-1, 2), addv=add)
        A.assemble()

    def report(self, x_local: np.ndarray) -> ContactReport:
        """The contact at a converged iterate (``report.ContactReport``)."""
        evaluation = self.evaluate(x_local)
        bodies = self.bodies
        per_body = tuple(
            BodyContact(body.name, evaluation.depth[k], evaluation.force[k],
                        self.eps * evaluation.depth[k], evaluation.tangential[k],
                        evaluation.elastic_slip[k], bodies.offsets[k].copy(), bodies.lowest(k),
                        bodies.zones[k])
            for k, body in enumerate(bodies.bodies)
        )  # fmt: skip
        pw = None if self.pw_rows is None else x_local[self.pw_rows].copy()
        deepest = bodies.deepest(self._all_positions + x_local[self._all_rows])
        return ContactReport(evaluation.current, per_body, pw, deepest)

    def commit(self, report: ContactReport) -> None:
        """Accept a converged step: its elastic slips and the bodies' positions."""
        self.slip_elastic = [body.elastic_slip.copy() for body in report.bodies]
        self.bodies.commit()
        self.last_report = report
