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
"""

from __future__ import annotations

from gpfem_fenicsx.compat import PETSc, dolfinx

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem

from gpfem_fenicsx.case.expressions import CompiledExpression, namespace

from .penalty import (
    ADHESION,
    COULOMB,
    FRICTIONLESS,
    contact_forces,
    contact_stiffness,
    tangential_update,
)  # fmt: skip
from .rigid_body import ConvexPart, RigidBody, plane_depth

_LAWS = {"frictionless": FRICTIONLESS, "coulomb": COULOMB, "adhesion": ADHESION}


class NodalContact:
    """Penalty contact of the scene's boundary nodes with the case's rigid bodies."""

    def __init__(self, scene, spec, reference_modulus: float):
        self.scene = scene
        self.penalty = float(spec.penalty)
        self.modulus = float(reference_modulus)
        names = namespace(scene.case)
        self.bodies = []
        self._motion = []
        self._friction = []
        self._zones = []
        Su = getattr(scene.case.material, "Su", 0.0)
        for i, b in enumerate(spec.bodies):
            parts = tuple(ConvexPart(np.reshape(np.asarray(p, float), (-1, 2))) for p in b.parts)
            self.bodies.append(RigidBody(b.name, parts, float(b.smoothing)))
            self._motion.append(tuple(
                CompiledExpression(f"contact.bodies.{i}.displacement_{c}",
                                   getattr(b, f"displacement_{c}"), names, ("t",))
                for c in ("x", "y")
            ))  # fmt: skip
            self._friction.append((_LAWS[b.friction], np.tan(np.radians(b.friction_angle)),
                                   b.adhesion_factor * Su, b.tangential_penalty))  # fmt: skip
            self._zones.append((np.asarray(b.zones, dtype=float), tuple(b.zone_names)))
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
        #: solution rows of every owned node, boundary or not (``deepest_particles``)
        self._all_rows = np.stack([to_solution[2 * owned], to_solution[2 * owned + 1]], 1)
        constrained = np.zeros(scene.solution.x.array.size, dtype=bool)
        for bc in scene.bcs:
            constrained[np.asarray(bc.dof_indices()[0])] = True
        self.free = ~constrained[self.rows]  # (n, 2)
        #: solution index of the pore pressure at each node (effective-stress Coulomb)
        self.pw_rows = None
        if scene.flow is not None:
            node_of_block = np.empty(V.dofmap.index_map.size_local
                                     + V.dofmap.index_map.num_ghosts, dtype=np.int64)  # fmt: skip
            node_of_block[scene.node_blocks("displacement")] = np.arange(mesh.geometry.x.shape[0])
            pw_blocks = scene.node_blocks("pore_pressure")[node_of_block[self.nodes]]
            self.pw_rows = scene.dof_maps["pore_pressure"][pw_blocks]
            self.pw_free = ~constrained[self.pw_rows]
        v = ufl.TestFunction(V)
        self._length_form = fem.form(v[0] * scene.ds)
        normal = ufl.FacetNormal(mesh)
        self._area_form = fem.form(ufl.dot(v, normal) * scene.volume_weight * scene.ds)
        #: converged elastic tangential gap g^e of each node against each body (history)
        self.slip_elastic = [np.zeros(self.nodes.size) for _ in self.bodies]
        self._trial_slip = [np.zeros(self.nodes.size) for _ in self.bodies]
        self.begin_step(0.0)
        self.previous_offsets = [o.copy() for o in self.offsets]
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
        #: step-start positions of every owned node (``deepest_particles``)
        self._all_positions = coords[: self._all_rows.shape[0], :2].copy()
        self.length = self._nodal(self._length_form)[:, 0]
        self.area_vector = self._nodal(self._area_form)
        self.eps = self.penalty * self.modulus / np.maximum(self.length, 1e-300)
        self.offsets = [np.array([float(mx(t=t_new)), float(my(t=t_new))])
                        for mx, my in self._motion]  # fmt: skip
        if hasattr(self, "previous_offsets"):
            self._freeze_planes()

    def _freeze_planes(self) -> None:
        """Entry planes of the step: from the step-start positions and body offsets."""
        self.planes = [body.entry_planes(self.positions, offset)
                       for body, offset in zip(self.bodies, self.previous_offsets)]  # fmt: skip

    def penetration_depths(self, points: np.ndarray) -> np.ndarray:
        """(bodies, k) depth of each point inside each body (<= 0 outside).

        At the last converged position: the remesher's view (``particles.bodies.Bodies``).
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        depths = np.zeros((len(self.bodies), points.shape[0]))
        for k, (body, offset) in enumerate(zip(self.bodies, self.previous_offsets)):
            depths[k] = body.penetration(points, offset)[0]
        return depths

    def project_outside(self, points: np.ndarray) -> np.ndarray:
        """Points inside a body moved onto its surface along the closest face's normal."""
        out = np.array(points, dtype=float, copy=True)
        for body, offset in zip(self.bodies, self.previous_offsets):
            depth, n = body.penetration(out, offset)
            out += depth[:, None] * n
        return out

    def wrap_paths(self, starts: np.ndarray, ends: np.ndarray, reach: float = 0.1) -> list:
        """The bodies' outlines that boundary chords a -> b cut off (last converged position).

        A tool's corner narrower than the particle spacing can pass between two boundary
        particles: their chord then crosses the tool and the cell behind it holds the corner,
        which the nodal contact cannot see.  For each chord whose line crosses a convex part
        between s = -reach and 1 + reach (its ends on or near the tool) the outline on the
        soil side (the left of a -> b) is returned as (chord index, path (k + 2, 2) from
        near a to near b, protrusion: the largest distance of the path from the chord); on a
        smoothed body the path is moved on to the smoothed outline.
        """
        starts = np.asarray(starts, float)
        ends = np.asarray(ends, float)
        found = {}
        for body, offset in zip(self.bodies, self.previous_offsets):
            for part in body.parts:
                s_in, s_out = part.line_interval(starts, ends, offset)
                crossing = (s_in < s_out) & (s_in > -reach) & (s_out < 1.0 + reach)
                for i in np.flatnonzero(crossing):
                    path, height = part.arc_left_of(starts[i], ends[i], offset)
                    if body.smoothing > 0.0:  # the outline the contact sees
                        path = body.onto_outline(path, offset)
                        chord = ends[i] - starts[i]
                        rel = path - starts[i]
                        height = float(np.max(chord[0] * rel[:, 1] - chord[1] * rel[:, 0])
                                       / max(float(np.hypot(*chord)), 1e-300))  # fmt: skip
                    if height > found.get(i, (None, 0.0))[1]:
                        found[i] = (path, height)
        return [(i, path, height) for i, (path, height) in sorted(found.items())]

    def deepest_particles(self, x_local: np.ndarray) -> dict[str, float]:
        """Per body, the largest depth (m) of any owned particle inside it, interior ones too.

        The penalty leaves the particles in contact a small depth eps ~ sigma_n h / (c E); a
        depth of the order of the particle spacing means the tool has passed between two
        boundary particles and cut into the soil, which the nodal contact cannot see.
        """
        current = self._all_positions + x_local[self._all_rows]
        return {body.name: float(body.penetration(current, offset)[0].max(initial=0.0))
                for body, offset in zip(self.bodies, self.offsets)}  # fmt: skip

    def continue_from(self, previous: NodalContact, slips: list[np.ndarray] | None) -> None:
        """Take over the body positions of the last converged step (after a remesh).

        ``slips``: per body, the transferred elastic slip of this object's nodes.
        """
        self._take_over(previous.previous_offsets, previous.offsets, slips)

    def restore_positions(self, offsets, slips: list[np.ndarray]) -> None:
        """Body offsets of the last converged step and the nodes' elastic slips (a resume)."""
        self._take_over(offsets, offsets, slips)

    def _take_over(self, previous_offsets, offsets, slips: list[np.ndarray] | None) -> None:
        """Set the body positions (start of step, current) and the nodes' elastic slips."""
        self.previous_offsets = [np.asarray(o, dtype=float).copy() for o in previous_offsets]
        self.offsets = [np.asarray(o, dtype=float).copy() for o in offsets]
        if slips is not None:
            self.slip_elastic = [np.asarray(s, dtype=float).copy() for s in slips]
            self._trial_slip = [s.copy() for s in self.slip_elastic]
        self._freeze_planes()

    # ------------------------------------------------------------ fixed active set
    #: per body, the nodes held active during a Newton solve (``contact.active_set = fixed``)
    fixed_set = None

    def _signed_depth(self, k: int, current: np.ndarray):
        """Signed depth (v - y) . n (negative outside) and normal n of the first part's plane."""
        plane = self.planes[k][0]
        return plane_depth(current, self.offsets[k], plane), plane[0]

    #: with ``growing``, nodes that penetrate at an iterate join the held set at once
    growing = False

    def freeze_active_set(self, x_local: np.ndarray, growing: bool = False) -> None:
        """Hold the nodes that penetrate at x as the active set of the next solve."""
        self.fixed_set = None
        self.growing = False
        self.fixed_set = [d > 0.0 for d, _, _, _ in self._state(x_local)]
        self.growing = growing

    def update_active_set(self, x_local: np.ndarray) -> int:
        """Correct the frozen set after a solve; returns the changes on this rank.

        Held nodes now outside (in tension) are released, free nodes now inside are added,
        and so are free nodes whose path through the step crossed the body (a node released
        and then carried through a thin tool by its neighbours ends outside it: tunnelling);
        0 changes means the solution satisfies the contact conditions exactly.
        """
        du = np.stack([x_local[self.rows[:, 0]], x_local[self.rows[:, 1]]], 1)
        current = self.positions + du
        changes = 0
        for k in range(len(self.bodies)):
            signed, _ = self._signed_depth(k, current)
            depth, _ = self.bodies[k].penetration(current, self.offsets[k], self.planes[k])
            crossed = self.bodies[k].swept(self.positions, current, self.previous_offsets[k],
                                           self.offsets[k])  # fmt: skip
            new = np.where(self.fixed_set[k], signed > 0.0, (depth > 0.0) | crossed)
            changes += int(np.count_nonzero(new != self.fixed_set[k]))
            self.fixed_set[k] = new
        return changes

    def release_active_set(self) -> None:
        """Back to the active set detected at every evaluation."""
        self.fixed_set = None
        self.growing = False

    def commit(self) -> None:
        """Accept the last evaluation's tangential state and body positions (converged step)."""
        self.slip_elastic = [s.copy() for s in self._trial_slip]
        self.previous_offsets = [o.copy() for o in self.offsets]

    def _state(self, x_local: np.ndarray):
        """Per body: depth, forces on the soil and their derivatives.

        Returns per body (depth, F (n, 2), dR/du = -dF/du (n, 2, 2), dR/dpw = -dF/dpw (n, 2));
        the last is non-zero only for effective-stress Coulomb friction.

        F = A (eps_N d n + t tau) with t from ``tangential_update``; d depends on u through
        -n, the slip s = (du - d offset) . tau through tau = (-n_y, n_x).
        """
        du = np.stack([x_local[self.rows[:, 0]], x_local[self.rows[:, 1]]], 1)
        current = self.positions + du
        pw = None if self.pw_rows is None else x_local[self.pw_rows]
        out = []
        #: nodes in contact with any body at the last evaluation (refinement near contact)
        self.touching = np.zeros(self.nodes.size, dtype=bool)
        self.current = current
        #: per body (normal stress eps_N d, tangential stress t) of each node (interface output)
        self.tractions = []
        for k, (body, offset) in enumerate(zip(self.bodies, self.offsets)):
            depth, n = body.penetration(current, offset, self.planes[k])
            if self.fixed_set is not None:  # the step's frozen active set (signed depth)
                if self.growing:  # nodes penetrating at this iterate join it
                    self.fixed_set[k] |= depth > 0.0
                signed, n = self._signed_depth(k, current)
                depth = np.where(self.fixed_set[k], signed, 0.0)
            area = np.maximum(-np.einsum("ni,ni->n", self.area_vector, n), 0.0)
            depth = np.where(area > 0.0, depth, 0.0)  # a node facing away cannot touch
            self.touching |= depth > 0.0
            tau = np.stack([-n[:, 1], n[:, 0]], 1)
            law, mu, adhesion, ratio = self._friction[k]
            slip = np.einsum("ni,ni->n", du - (offset - self.previous_offsets[k]), tau)
            t, g_e, dt_ds, dt_dd, dt_dpw = tangential_update(
                law, self.slip_elastic[k], slip, depth, self.eps, ratio * self.eps, mu, adhesion,
                pw,
            )  # fmt: skip
            self._trial_slip[k] = g_e
            self.tractions.append((self.eps * depth, t))
            force = contact_forces(depth, n, area, self.eps) + (area * t)[:, None] * tau
            # dR/du = -dF/du, F = A (eps_N d n + t tau), dd/du = -n, ds/du = tau:
            # normal block eps_N A n n, tangential -A dt/ds tau tau + A dt/dd tau n
            K = contact_stiffness(depth, n, area, self.eps)
            if self.fixed_set is not None:  # the frozen set is active whatever the sign of d
                on = (self.fixed_set[k] & (area > 0.0)).astype(float)
                K = (self.eps * area * on)[:, None, None] * np.einsum("ni,nj->nij", n, n)
            K -= (area * dt_ds)[:, None, None] * np.einsum("ni,nj->nij", tau, tau)
            K += (area * dt_dd)[:, None, None] * np.einsum("ni,nj->nij", tau, n)
            K_pw = -(area * dt_dpw)[:, None] * tau
            out.append((depth, force, K, K_pw))
        return out

    def add_residual(self, x_local: np.ndarray, b_local: np.ndarray) -> None:
        """B -= F (the residual is internal - external) at the candidate nodes."""
        for _, force, _, _ in self._state(x_local):
            np.subtract.at(b_local, self.rows[:, 0], force[:, 0])
            np.subtract.at(b_local, self.rows[:, 1], force[:, 1])

    def add_jacobian(self, A, x_local: np.ndarray) -> None:
        """Add the 2x2 nodal blocks (Dirichlet rows/columns masked) and re-assemble A."""
        for k, (depth, _, K, K_pw) in enumerate(self._state(x_local)):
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

    def body_forces(self, x_local: np.ndarray) -> dict[str, np.ndarray]:
        """Force each body applies to the soil, summed over this rank's nodes (N/m or N/rad).

        A body with ``zones`` also gets ``<name>_<zone>`` entries: the force of the nodes
        whose current height relative to the body lies in each zone.
        """
        states = self._state(x_local)
        out = {}
        for k, (body, (_, force, _, _)) in enumerate(zip(self.bodies, states)):
            out[body.name] = force.sum(axis=0)
            levels, names = self._zones[k]
            if names:
                zone = np.searchsorted(levels + self.offsets[k][1], self.current[:, 1])
                for z, zone_name in enumerate(names):
                    out[f"{body.name}_{zone_name}"] = force[zone == z].sum(axis=0)
        return out

    def interface(self, x_local: np.ndarray, body: int) -> dict[str, np.ndarray]:
        """This rank's nodes touching a body, with their contact stresses.

        Current position, height above the body's lowest point, normal stress eps_N d
        (compression positive), tangential stress t (along tau = (-n_y, n_x)) and pw.
        """
        states = self._state(x_local)
        depth = states[body][0]
        normal, tangential = self.tractions[body]
        on = depth > 0.0
        lowest = min(float(p.vertices[:, 1].min()) for p in self.bodies[body].parts)
        pw = x_local[self.pw_rows][on] if self.pw_rows is not None else np.full(on.sum(), np.nan)
        return {
            "x": self.current[on, 0],
            "y": self.current[on, 1],
            "height": self.current[on, 1] - (lowest + self.offsets[body][1]),
            "normal_stress": normal[on],
            "tangential_stress": tangential[on],
            "pore_pressure": pw,
        }

    def tool_probe_sums(self, x_local: np.ndarray, body: int, point,
                        radius: float) -> tuple[int, float, float]:  # fmt: skip
        """(count, sum of pw, sum of sigma_n) of this rank's nodes touching a body near a point.

        Nodes within ``radius`` of the point (in the body's original coordinates); the sums
        are added over the ranks for the average.
        """
        if self.nodes.size == 0:
            return 0, 0.0, 0.0
        depth, _, _, _ = self._state(x_local)[body]
        target = np.asarray(point, dtype=float) + self.offsets[body]
        near = (np.hypot(*(self.current - target).T) <= radius) & (depth > 0.0)
        pw = float(x_local[self.pw_rows[near]].sum()) if self.pw_rows is not None else 0.0
        return int(near.sum()), pw, float((self.eps * depth)[near].sum())

    def tool_probe(self, x_local: np.ndarray, body: int, point) -> tuple[float, float, float]:
        """(distance, pw, sigma_n) of this rank's boundary node nearest to a point of a body.

        ``point`` is in the body's original coordinates; pw is NaN without pore pressure and
        sigma_n = eps_N d is the node's contact normal stress on that body (0 off contact).
        """
        if self.nodes.size == 0:
            return np.inf, np.nan, 0.0
        depth, _, _, _ = self._state(x_local)[body]
        target = np.asarray(point, dtype=float) + self.offsets[body]
        k = int(np.argmin(np.hypot(*(self.current - target).T)))
        distance = float(np.hypot(*(self.current[k] - target)))
        pw = float(x_local[self.pw_rows[k]]) if self.pw_rows is not None else np.nan
        return distance, pw, float(self.eps[k] * depth[k])
