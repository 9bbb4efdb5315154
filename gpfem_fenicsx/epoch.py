"""One mesh epoch of a run, and the passage from one epoch to the next (PFEM remeshing).

An :class:`Epoch` holds everything tied to one mesh: the scene, the formulation's compiled
forms (bound to the new mesh from the FFCx cache), the constitutive bridge, the contact
object, the SNES solver, the step predictor and the recorder.  :func:`remesh_epoch` gathers
the particles' state (nodal: total displacement, original position, the formulation's total
fields, the predictor's last increment, contact slip; Gauss points: the material history and
the kinematic history), lets the particle manager rebuild the cloud on rank 0, distributes
the new mesh and builds the next epoch from the transferred arrays.  Only ``simulation``
imports this module.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from gpfem_fenicsx.compat import MPI, dolfinx  # noqa: F401  (import guard first)

import numpy as np
from dolfinx import fem

from gpfem_fenicsx.compiled_forms import FormCompiler
from gpfem_fenicsx.constitutive import ConstitutiveBridge
from gpfem_fenicsx.diagnostics import cell_jump_indicator
from gpfem_fenicsx.formulations import get_formulation
from gpfem_fenicsx.geometry import TaggedMesh
from gpfem_fenicsx.output.fields import FieldWriter
from gpfem_fenicsx.output.plots import plot_mesh_field
from gpfem_fenicsx.output.snapshot import StateSnapshot
from gpfem_fenicsx.output.strain import almansi_strain
from gpfem_fenicsx.particles.cloud import distribute_cloud, gather_cloud, scatter_to_nodes
from gpfem_fenicsx.particles.geometry import mean_edge_length_at_nodes
from gpfem_fenicsx.particles.state import GaussField, NodalField, ParticleState
from gpfem_fenicsx.scene import Scene
from gpfem_fenicsx.solver import NonlinearSolver, petsc_options
from gpfem_fenicsx.solver.convergence import BlockConvergence, TermMagnitudes
from gpfem_fenicsx.timing import timed


class Predictor:
    """Initial guess of a step: the last step's increment, scaled to the new step size.

    Incremental fields (displacement) start from r du_n, total fields (pressure, dilatation)
    from w_n + r (w_n - w_{n-1}), r = dt / dt_n; the first step starts from zero increments.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        self.converged = scene.solution.x.array.copy()  # total fields at the last converged step
        self.step = None  # last converged change of every entry
        self.dt = None
        self.extrapolated = False
        self._incremental = np.zeros(self.converged.size, dtype=bool)
        for name, inc in scene.incremental.items():
            if inc:
                self._incremental[scene.dof_maps[name]] = True

    def guess(self, dt: float, extrapolate: bool = True) -> None:
        """Write the initial guess of a step of size dt into the solution."""
        x = self.scene.solution.x.array
        base = np.where(self._incremental, 0.0, self.converged)
        self.extrapolated = extrapolate and self.step is not None
        x[:] = base + self.step * (dt / self.dt) if self.extrapolated else base

    def accept(self, dt: float) -> None:
        """Record the converged step of size dt (its change is the next extrapolation)."""
        x = self.scene.solution.x.array
        self.step = np.where(self._incremental, x, x - self.converged)
        self.converged = np.where(self._incremental, 0.0, x)
        self.dt = dt


def stress_invariants(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean stress p = tr(sigma)/3 and sqrt(J2), J2 = s:s/2, of (n, 4) [xx, yy, xy, hoop]."""
    mean = (sigma[:, 0] + sigma[:, 1] + sigma[:, 3]) / 3.0
    dev = sigma - mean[:, None] * np.array([1.0, 1.0, 0.0, 1.0])
    j2 = 0.5 * (dev[:, 0] ** 2 + dev[:, 1] ** 2 + dev[:, 3] ** 2) + dev[:, 2] ** 2
    return mean, np.sqrt(j2)


class Recorder:
    """Reactions, probes and field output for the current scene."""

    def __init__(self, scene: Scene, bridge: ConstitutiveBridge, fields: FieldWriter,
                 formulation, compiler: FormCompiler, contact=None):  # fmt: skip
        case = scene.case
        self.scene = scene
        self.bridge = bridge
        self.contact = contact
        # the formulation's mean-stress field replaces the kernel's mean in the output stress
        self._mean_field = None
        if formulation.mean_stress_field is not None:
            self._mean_field = compiler.expression(
                "mean_stress", scene.parts[formulation.mean_stress_field], scene.quadrature_points
            )
        self.labels = ("r", "z") if scene.axisymmetric else ("x", "y")
        to_solution = scene.dof_maps["displacement"]
        self.reaction_dofs = {
            b: [to_solution[scene.boundary_dofs(b, c)] for c in (0, 1)]
            for b in case.output.reactions
        }
        #: per radial-reaction boundary: (solution rows (n, 2), geometry nodes (n,))
        self.radial_dofs = {}
        nodes = scene.dof_nodes("displacement")
        for b in case.output.radial_reactions:
            dofs = scene.boundary_dofs(b, 0)  # x dofs 2k: the y dof of the node is 2k + 1
            self.radial_dofs[b] = (to_solution[np.stack([dofs, dofs + 1], 1)], nodes[dofs // 2])
        self.probe_dofs = {
            b: [scene.boundary_dofs(b, c) for c in (0, 1)] for b in case.output.probes
        }
        self.point_dofs = {
            p.name: scene.nearest_node_dofs(p.x, p.y) for p in case.output.point_probes
        }
        bodies = [b.name for b in case.contact.bodies]
        #: points attached to rigid bodies: (name, body index, (x, y))
        self.tool_probes = [(p.name, bodies.index(p.body), (p.x, p.y), p.radius)
                            for p in case.output.tool_probes]  # fmt: skip
        #: pore pressure at the point probes (hydro-mechanical scenes only)
        self.point_pressure_dofs = {}
        if scene.flow is not None:
            self.point_pressure_dofs = {
                p.name: scene.nearest_node_dofs(p.x, p.y, "pore_pressure")
                for p in case.output.point_probes
            }
        self.fields = fields

    def contact_report(self):
        """The contact report of the last converged step (at the current state if none)."""
        if self.contact.last_report is not None:
            return self.contact.last_report
        return self.contact.report(self.scene.solution.x.array)

    @timed("output")
    def reactions(self, solver: NonlinearSolver, contact=None) -> dict[str, float]:
        """Reaction force on each listed boundary and each rigid body (N/m or N/rad).

        ``contact``: the step's ``contact.ContactReport`` (the bodies' forces).
        """
        out = {}
        if contact is not None:  # force of each rigid body on the soil
            for name, force in contact.body_forces().items():
                for label, value in zip(self.labels, force):
                    out[f"reaction_{name}_{label}"] = self.scene.comm.allreduce(float(value))
            touching = int(np.count_nonzero(contact.touching))
            out["contact_nodes"] = self.scene.comm.allreduce(touching)
            for name, depth in contact.deepest.items():
                out[f"deepest_in_{name}"] = self.scene.comm.allreduce(depth, op=MPI.MAX)
            for body in contact.bodies:  # the body's displacement (the same on every rank)
                out[f"u_{body.name}_x"], out[f"u_{body.name}_y"] = map(float, body.offset)
        if not (self.reaction_dofs or self.radial_dofs):
            return out
        vec = solver.internal_force()
        local = vec.array_r
        for b, per_comp in self.reaction_dofs.items():
            for label, dofs in zip(self.labels, per_comp):
                out[f"reaction_{b}_{label}"] = self.scene.comm.allreduce(float(local[dofs].sum()))
        # current positions: the step's start geometry plus the converged increment
        x = self.scene.solution.x.array
        for b, (rows, nodes) in self.radial_dofs.items():
            position = self.scene.mesh.geometry.x[nodes, :2] + x[rows]
            unit = position / np.linalg.norm(position, axis=1)[:, None]
            value = float(np.sum(local[rows] * unit))
            out[f"reaction_{b}_radial"] = self.scene.comm.allreduce(value)
        vec.destroy()
        return out

    @timed("output")
    def probes(self, total: np.ndarray) -> dict[str, float]:
        """Mean total displacement of each listed boundary (m) and the point probes.

        Point probes: their displacement and, with pore pressure, their pw (Pa).
        """
        comm, out = self.scene.comm, {}
        # one reduction for every boundary mean (sum, count) and point value (owned by one rank)
        keys, values = [], []
        for b, per_comp in self.probe_dofs.items():
            for label, dofs in zip(self.labels, per_comp):
                keys.append(f"u_{b}_{label}")
                values += [float(total[dofs].sum()), float(dofs.size)]
        for name, dofs in self.point_dofs.items():
            for label, c in zip(self.labels, (0, 1)):
                keys.append(f"u_{name}_{label}")
                values += [float(total[dofs[c]]) if dofs is not None else 0.0, -1.0]
        if self.point_pressure_dofs:
            pw = self.scene.field_values("pore_pressure")
            for name, dof in self.point_pressure_dofs.items():
                keys.append(f"pw_{name}")
                values += [float(pw[dof]) if dof is not None else 0.0, -1.0]
        if keys:
            reduced = np.array(values, dtype=np.float64)
            comm.Allreduce(MPI.IN_PLACE, reduced, op=MPI.SUM)
            for key, (value, count) in zip(keys, reduced.reshape(-1, 2), strict=True):
                out[key] = float(value / max(count, 1.0)) if count >= 0.0 else float(value)
        contact = self.contact_report() if self.tool_probes else None
        for name, body, point, radius in self.tool_probes:
            count = 0
            if radius > 0:  # the average over the touching particles within the radius
                sums = contact.tool_probe_sums(body, point, radius)
                count, pw_sum, normal_sum = (comm.allreduce(v) for v in sums)
                if count:
                    pw, normal = pw_sum / count, normal_sum / count
            if count == 0:  # the nearest particle (none touches within the radius)
                distance, pw, normal = contact.tool_probe(body, point)
                winner = comm.allreduce((distance, comm.rank), op=MPI.MIN)[1]
                pw, normal = comm.bcast((pw, normal), root=winner)
            if self.scene.flow is not None:
                out[f"pw_{name}"] = pw
            out[f"sn_{name}"] = normal
        return out

    def cell_stress(self) -> np.ndarray:
        """(cells, 4) Cauchy stress in equilibrium, cell averages (u-p: dev(kernel) + p 1)."""
        scene = self.scene
        npts = scene.quadrature_points.shape[0]
        sigma = self.bridge.cauchy_stress().reshape(scene.num_cells, npts, 4)
        if self._mean_field is not None:  # u-p, u-J-p: dev(sigma_kernel) + p 1
            cells = np.arange(scene.num_cells, dtype=np.int32)
            p = self._mean_field.eval(scene.mesh, cells).reshape(scene.num_cells, npts)
            shift = p - (sigma[..., 0] + sigma[..., 1] + sigma[..., 3]) / 3.0
            sigma = sigma.copy()
            for k in (0, 1, 3):
                sigma[..., k] += shift
        return sigma.mean(axis=1)

    def pressure_oscillation(self) -> float:
        """Cell-jump indicator of the mean stress (``diagnostics.cell_jump_indicator``)."""
        sigma = self.cell_stress()
        return cell_jump_indicator(self.scene.mesh, (sigma[:, 0] + sigma[:, 1] + sigma[:, 3]) / 3)

    def plot_state(self, path: Path) -> None:
        """Deformed mesh coloured by the plastic state (the first scalar history variable)."""
        scene = self.scene
        state = self.bridge.material.scalar_state(scene.material_history)
        if not state:
            return
        name, values = next(iter(state.items()))
        npts = scene.quadrature_points.shape[0]
        ncells = scene.mesh.topology.index_map(scene.mesh.topology.dim).size_local
        cell_values = values.reshape(scene.num_cells, npts).mean(axis=1)[:ncells]
        cells = scene.mesh.geometry.dofmaps[0][:ncells]
        gathered = scene.comm.gather((scene.mesh.geometry.x[:, :2].copy(), cells, cell_values))
        bodies = self.body_outlines()
        if scene.comm.rank == 0:
            plot_mesh_field(gathered, name.replace("_", " "), path, scene.case.name, bodies)

    def almansi_strain(self) -> np.ndarray:
        """(cells, 4) Euler-Almansi strain of each local cell (``output.strain``).

        From the particles' original positions and the current ones.
        """
        scene = self.scene
        cells = scene.mesh.geometry.dofmaps[0]
        return almansi_strain(scene.mesh.geometry.x[:, :2], scene.reference_nodes, cells,
                              scene.axisymmetric)  # fmt: skip

    def snapshot(self) -> StateSnapshot | None:
        """The current state gathered on rank 0 (None elsewhere).

        Particles and their original positions, owned cells, cell averages (stress,
        invariants, state, Almansi strain), nodal pore pressure and, per rigid body, the
        particles touching it.
        """
        scene = self.scene
        ncells = scene.mesh.topology.index_map(scene.mesh.topology.dim).size_local
        npts = scene.quadrature_points.shape[0]
        sigma = self.cell_stress()[:ncells]
        mean, sqrt_j2 = stress_invariants(sigma)
        cell = {"cauchy_stress": sigma, "mean_stress": mean, "sqrt_J2": sqrt_j2,
                "almansi_strain": self.almansi_strain()[:ncells]}  # fmt: skip
        for name, values in self.bridge.material.scalar_state(scene.material_history).items():
            cell[name] = values.reshape(scene.num_cells, npts).mean(axis=1)[:ncells]
        nodal = {}
        if scene.flow is not None:
            pw = scene.field_values("pore_pressure")[scene.node_blocks("pore_pressure")]
            nodal["pore_pressure"] = pw
        interfaces = {}
        if self.contact is not None:
            contact = self.contact_report()
            for k, body in enumerate(scene.case.contact.bodies):
                interfaces[body.name] = contact.interface(k)
        piece = (scene.mesh.geometry.x[:, :2].copy(), scene.reference_nodes.copy(),
                 scene.mesh.geometry.dofmaps[0][:ncells].copy(), cell, nodal,
                 interfaces)  # fmt: skip
        pieces = scene.comm.gather(piece)
        if scene.comm.rank != 0:
            return None
        return StateSnapshot.merge(pieces, scene.axisymmetric)

    @timed("output")
    def write_fields(self, t: float, total: np.ndarray) -> None:
        """Displacement (P1) and cell averages of stress and state at load factor t.

        Cells: Cauchy stress, volume ratio, mean stress, von Mises and the material's scalar
        state (plastic multiplier or plastic volumetric strain, pc).
        """
        scene = self.scene
        npts = scene.quadrature_points.shape[0]
        sigma = self.cell_stress()
        J = scene.history["volume_ratio"].reshape(scene.num_cells, npts).mean(axis=1)
        tensor = np.zeros((scene.num_cells, 3, 3))
        tensor[:, 0, 0], tensor[:, 1, 1], tensor[:, 2, 2] = sigma[:, 0], sigma[:, 1], sigma[:, 3]
        tensor[:, 0, 1] = tensor[:, 1, 0] = sigma[:, 2]
        mean, sqrt_j2 = stress_invariants(sigma)
        von_mises = np.sqrt(3.0) * sqrt_j2
        e = self.almansi_strain()
        almansi = np.zeros((scene.num_cells, 3, 3))
        almansi[:, 0, 0], almansi[:, 1, 1], almansi[:, 2, 2] = e[:, 0], e[:, 1], e[:, 3]
        almansi[:, 0, 1] = almansi[:, 1, 0] = e[:, 2]
        cell = {"cauchy_stress": tensor, "volume_ratio": J, "mean_stress": mean,
                "von_mises_stress": von_mises, "almansi_strain": almansi}  # fmt: skip
        for name, values in self.bridge.material.scalar_state(scene.material_history).items():
            cell[name] = values.reshape(scene.num_cells, npts).mean(axis=1)
        nodal = {"displacement": total.reshape(-1, 2)[scene.node_blocks("displacement")]}
        for name, space in scene.spaces.items():
            if name != "displacement":
                bs = space.dofmap.bs
                values = scene.field_values(name).reshape(-1, bs)[scene.node_blocks(name)]
                nodal[name] = values[:, 0] if bs == 1 else values
                cell.pop(name, None)  # the nodal unknown (u-p: mean_stress) takes the name
        loading = scene.case.loading
        time = loading.physical_time(t) if loading.schedule else t
        self.fields.write(scene.mesh, time, nodal=nodal, cell=cell, bodies=self.body_outlines())

    def body_outlines(self) -> list[np.ndarray]:
        """The rigid bodies' convex parts, (k, 2) each, at their current position."""
        if self.contact is None:
            return []
        rigid = self.contact.bodies
        return [part.vertices + offset for body, offset in zip(rigid.bodies, rigid.offsets)
                for part in body.parts]  # fmt: skip


def compose(case, material, tagged_mesh: TaggedMesh, reference_nodes: np.ndarray | None = None,
            compiler: FormCompiler | None = None):  # fmt: skip
    """(Scene, formulation, constitutive bridge) of a validated case on one mesh; no solver.

    ``compiler``: the run's compiled kernels (a new one if None).
    """
    if compiler is None:
        compiler = FormCompiler(tagged_mesh.mesh.comm)
    formulation_cls = get_formulation(case.formulation)
    scene = Scene(tagged_mesh, case, formulation_cls.requirements, material, reference_nodes)
    formulation = formulation_cls(scene)
    bridge = ConstitutiveBridge(scene, material, formulation.kinematic_input,
                                formulation.history_update, compiler,
                                formulation.cauchy_divisor)  # fmt: skip
    return scene, formulation, bridge


class Epoch:
    """Scene, forms, bridge, contact, solver, predictor and recorder of one mesh."""

    def __init__(self, case, material, tagged_mesh: TaggedMesh, fields: FieldWriter,
                 reference_nodes: np.ndarray | None = None,
                 compiler: FormCompiler | None = None):  # fmt: skip
        """``compiler``: the run's compiled kernels, shared by its epochs (new if None)."""
        self.case = case
        self.material = material
        self.tagged_mesh = tagged_mesh
        if compiler is None:
            compiler = FormCompiler(tagged_mesh.mesh.comm)
        self.compiler = compiler
        scene, formulation, bridge = compose(case, material, tagged_mesh, reference_nodes,
                                             compiler)  # fmt: skip
        self.scene, self.formulation, self.bridge = scene, formulation, bridge
        residual = compiler.form("residual", formulation.residual)
        jacobian = compiler.form("jacobian", formulation.jacobian)
        options = petsc_options(case.solver, atol=case.solver.atol)
        self.contact = None
        if case.contact.bodies:  # no contact terms at all without a body
            from gpfem_fenicsx.contact.nodal import NodalContact

            self.contact = NodalContact(scene, case.contact, case.material.reference_modulus,
                                        compiler)  # fmt: skip
        self._node_size = None
        convergence = BlockConvergence(
            self.convergence_blocks(), case.solver.rtol, case.solver.atol, options["snes_stol"],
            case.solver.max_iterations, scene.comm,
            magnitudes=TermMagnitudes(formulation.residual, scene.unknown_space, compiler),
            precision=self.state_precision,
        )  # fmt: skip
        self.solver = NonlinearSolver(residual, jacobian, scene.solution, scene.bcs,
                                      bridge.residual_update, options, scene.stiffness_scale,
                                      self.contact, before_jacobian=bridge.update,
                                      convergence=convergence)  # fmt: skip
        if case.solver.inversion_guard > 0.0:
            cells = scene.mesh.geometry.dofmaps[0]
            #: geometry nodes (c, 3) and solution rows (c, 3, 2) of each local cell's vertices
            self._vertex_nodes = np.asarray(cells)
            blocks = scene.node_blocks("displacement")[self._vertex_nodes]
            self._vertex_rows = scene.dof_maps["displacement"][2 * blocks[..., None] + [0, 1]]
            self.solver.set_direction_limit(self.inversion_limit)
        self.predictor = Predictor(scene)
        self.recorder = Recorder(scene, bridge, fields, formulation, compiler, self.contact)
        #: accumulated plastic measure per Gauss point at the last remesh (refinement)
        self.plastic_baseline = None
        #: initial mesh size carried by each local geometry node (remeshing only)
        self.initial_size = None

    def convergence_blocks(self) -> dict[str, np.ndarray]:
        """Owned solution rows of each field and of the Dirichlet rows ("prescribed").

        Dirichlet rows k (x - g) are a block of their own: they hold after one update, and
        their round-off k eps |g| must not set the floor of the field's equations.
        """
        scene = self.scene
        owned = scene.owned_solution_size()
        prescribed = np.unique(np.concatenate(
            [bc.dof_indices()[0] for bc in scene.bcs] or [np.zeros(0, np.int32)]))  # fmt: skip
        prescribed = prescribed[prescribed < owned]
        blocks = {name: np.setdiff1d(rows[rows < owned], prescribed)
                  for name, rows in scene.dof_maps.items()}  # fmt: skip
        blocks["prescribed"] = prescribed
        return blocks

    def set_load_step(self, t_old: float, t_new: float) -> None:
        """The scene's loads for the step; the convergence blocks follow a changed Dirichlet set."""
        if self.scene.set_load_step(t_old, t_new):
            self.solver.convergence.set_blocks(self.convergence_blocks())

    def state_precision(self) -> np.ndarray:
        """Owned absolute precision / eps of each unknown (``convergence.BlockConvergence``).

        A displacement is known to eps h (h: the mean edge length at its node, so that the
        strain is known to eps); a scalar field to eps |reference + value|
        (``FieldSpec.reference``).
        """
        scene = self.scene
        x = scene.solution.x.array
        precision = np.abs(x)
        for spec in scene.requirements.unknowns:
            if spec.reference:
                rows = scene.dof_maps[spec.name]
                precision[rows] = np.abs(spec.reference + x[rows])
        if self._node_size is None:
            cells = np.asarray(scene.mesh.geometry.dofmaps[0])
            size = mean_edge_length_at_nodes(scene.mesh.geometry.x[:, :2], cells)
            blocks = scene.node_blocks("displacement")
            per_block = np.zeros(blocks.max() + 1 if blocks.size else 0)
            per_block[blocks] = size
            self._node_size = np.repeat(per_block, 2)
        precision[scene.dof_maps["displacement"]] = self._node_size
        return precision[: scene.owned_solution_size()]

    def start_from_initial_state(self) -> None:
        """Stress of the initial state; the mixed pressure starts at its mean; initial pw."""
        scene, formulation = self.scene, self.formulation
        if scene.flow is not None:
            scene.solution.x.array[scene.dof_maps["pore_pressure"]] = scene.initial_pore_pressure()
            scene.commit_fields()
        self.bridge.update()
        if formulation.mean_stress_field is not None:
            tau0 = self.bridge.kirchhoff_stress
            mean0 = (tau0[:, 0] + tau0[:, 1] + tau0[:, 3]) / 3.0
            comm = scene.comm
            p0 = comm.allreduce(float(mean0.sum())) / comm.allreduce(mean0.size)
            scene.solution.x.array[scene.dof_maps[formulation.mean_stress_field]] = p0
        self.predictor = Predictor(scene)

    def destroy(self) -> None:
        """Release the PETSc objects."""
        self.solver.destroy()

    def imbalance(self, t: float) -> np.ndarray:
        """Owned out-of-balance forces of the current state at load factor t.

        Zero displacement increment, the loads and bodies at t: the residual the next step
        starts from (about the Newton tolerance after a converged step; the transfer error
        after a remesh).
        """
        scene = self.scene
        self.set_load_step(t, t)
        if self.contact is not None:
            self.contact.begin_step(t)
        x = scene.solution.x.array
        saved = x.copy()
        x[scene.dof_maps["displacement"]] = 0.0
        residual = self.solver.residual_at_current()
        x[:] = saved
        return residual

    def relative_norm(self, vector: np.ndarray) -> float:
        """Global 2-norm of an owned vector relative to the force scale E L."""
        total = self.scene.comm.allreduce(float(np.dot(vector, vector)))
        return float(np.sqrt(total)) / self.scene.force_scale

    def start_relaxation(self, t: float, duration: float) -> float:
        """Release the transfer imbalance over the load interval ``duration``.

        The residual at load factor t' after the remesh at t is R(u) - w R_0 with
        w = max(0, 1 - (t' - t) / duration) and R_0 the imbalance at zero increment: the
        first step starts in balance and the transfer error is removed in proportion to the
        load applied, so a cut step also releases less of it.  Returns |R_0| / (E L).
        """
        self._imbalance = self.imbalance(t)
        self._relax_from, self._relax_duration = t, duration
        return self.relative_norm(self._imbalance)

    def residual_peaks(self) -> dict[str, tuple[float, float, float]]:
        """Per field: the largest |entry| of the last residual and where (all ranks agree).

        After a failed Newton solve this tells which equation and which particle stall.
        """
        scene = self.scene
        residual = self.solver.b.array_r
        owned = self.solver.b.getLocalSize()
        out = {}
        for name, to_solution in scene.dof_maps.items():
            V = scene.spaces[name]
            bs = V.dofmap.index_map_bs
            local = np.flatnonzero(to_solution < owned)
            values = np.abs(residual[to_solution[local]]) if local.size else np.zeros(0)
            k = int(np.argmax(values)) if values.size else 0
            value = float(values[k]) if values.size else -1.0
            xy = V.tabulate_dof_coordinates()[local[k] // bs, :2] if values.size else np.zeros(2)
            best = scene.comm.allreduce((value, scene.comm.rank), op=MPI.MAX)
            xy = scene.comm.bcast(xy, root=best[1])
            out[name] = (best[0], float(xy[0]), float(xy[1]))
        return out

    def imbalance_location(self) -> tuple[float, float]:
        """Position of the particle with the largest transfer imbalance (all ranks agree)."""
        scene = self.scene
        owned = self._imbalance.size
        disp = scene.dof_maps["displacement"]
        disp = disp[disp < owned]
        force = np.abs(self._imbalance[disp])
        k = int(np.argmax(force)) if force.size else 0
        value = float(force[k]) if force.size else -1.0
        V = scene.spaces["displacement"]
        blocks = np.flatnonzero(scene.dof_maps["displacement"] < owned)
        xy = V.tabulate_dof_coordinates()[blocks[k] // 2, :2] if force.size else np.zeros(2)
        best = scene.comm.allreduce((value, scene.comm.rank), op=MPI.MAX)
        return tuple(scene.comm.bcast(xy, root=best[1]))

    def set_relaxation(self, t_new: float) -> None:
        """Residual offset of a step that ends at load factor t_new."""
        if getattr(self, "_relax_duration", 0.0) <= 0.0:
            self.solver.residual_offset = None
            return
        weight = 1.0 - (t_new - self._relax_from) / self._relax_duration
        self.solver.residual_offset = weight * self._imbalance if weight > 0 else None

    def inversion_limit(self, x_local: np.ndarray, y_local: np.ndarray) -> float:
        """Largest fraction (<= 1) of the Newton update -y keeping every cell's area.

        Every cell stays above ``solver.inversion_guard`` (eta) times its area at the
        iterate x.  With vertex positions p_i = X_i + u_i (X the step-start geometry, u
        the increment) and update d_i = -y_i, twice the area of a triangle along the update is
        c0 + c1 lambda + c2 lambda^2, c0 = a1 x a2, c1 = a1 x b2 + b1 x a2, c2 = b1 x b2
        (a_k = p_k - p_0, b_k = d_k - d_0); the factor is the smallest positive root of
        (c2 / c0) lambda^2 + (c1 / c0) lambda + 1 - eta = 0 over the cells.  A Newton
        update that folds one boundary particle over its neighbour (the sampler's soil
        surface at the tube's inner face) makes the kernel fail on an inverted cell; this
        shortens it instead, the line search then working on a valid iterate.
        """
        eta = self.case.solver.inversion_guard
        rows = self._vertex_rows
        points = self.scene.mesh.geometry.x[self._vertex_nodes, :2] + x_local[rows]
        update = -y_local[rows]

        def cross(u, v):
            return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

        a1, a2 = points[:, 1] - points[:, 0], points[:, 2] - points[:, 0]
        b1, b2 = update[:, 1] - update[:, 0], update[:, 2] - update[:, 0]
        c0 = cross(a1, a2)
        valid = c0 > 0.0
        if not np.any(valid):
            return 1.0
        lin = (cross(a1, b2) + cross(b1, a2))[valid] / c0[valid]
        quad = cross(b1, b2)[valid] / c0[valid]
        constant = 1.0 - eta
        roots = np.full(lin.shape, np.inf)
        linear = np.abs(quad) <= 1e-12 * (1.0 + np.abs(lin))
        shrinking = linear & (lin < 0.0)
        roots[shrinking] = -constant / lin[shrinking]
        q = ~linear
        disc = lin[q] ** 2 - 4.0 * quad[q] * constant
        real = disc >= 0.0
        sq = np.sqrt(np.where(real, disc, 0.0))
        r1 = (-lin[q] - sq) / (2.0 * quad[q])
        r2 = (-lin[q] + sq) / (2.0 * quad[q])
        r1 = np.where(r1 > 0.0, r1, np.inf)
        r2 = np.where(r2 > 0.0, r2, np.inf)
        roots[q] = np.where(real, np.minimum(r1, r2), np.inf)
        return float(min(1.0, roots.min()))

    # ------------------------------------------------------------------ state in arrays
    def plastic_indicator(self) -> np.ndarray:
        """(local cells,) increment of the plastic measure since the last remesh."""
        scene = self.scene
        measure = self.material.plastic_measure(scene.material_history)
        if measure is None:
            return np.zeros(scene.num_cells)
        measure = measure.reshape(scene.num_cells, -1)
        base = 0.0 if self.plastic_baseline is None else self.plastic_baseline
        return (measure - base).mean(axis=1)

    def particle_state(self, total: np.ndarray, checkpoint: bool = False) -> ParticleState:
        """The values per local geometry node and cell that a remesh or checkpoint carries.

        Nodal: reference position, total displacement, initial size, the non-incremental
        unknowns, the predictor's last increment, per body the elastic slip and (a remesh
        input) whether the particle touches a body.  Gauss points: the material and
        kinematic history.  ``checkpoint`` adds what a remesh resets but a resumed run must
        keep: the plastic measure at the last remesh (the refinement indicator's baseline)
        and, within a relaxation window, the transfer imbalance still being released.
        """
        scene = self.scene
        ncell = scene.num_cells
        x, step = scene.solution.x.array, self.predictor.step
        unknowns = tuple(NodalField(name, self._per_node(x, name))
                         for name, incremental in scene.incremental.items()
                         if not incremental)  # fmt: skip
        increments = () if step is None else tuple(
            NodalField(name, self._per_node(step, name)) for name in scene.incremental)
        slices = self.material.history_slices()
        material = tuple(GaussField(var.name, scene.material_history[:, slices[var.name]]
                                    .reshape(ncell, -1, var.size), var.kind)
                         for var in self.material.history)  # fmt: skip
        kinematic = tuple(GaussField(h.name, scene.history[h.name].reshape(ncell, -1, h.size),
                                     h.kind)
                          for h in scene.requirements.kinematic_history)  # fmt: skip
        in_contact, slips = None, ()
        if self.contact is not None:
            n = scene.reference_nodes.shape[0]
            nodes = self.scene.dof_nodes("displacement")[self.contact.nodes]
            in_contact = np.zeros(n, dtype=bool)
            if self.contact.last_report is not None:
                in_contact[nodes] = self.contact.last_report.touching
            slips = tuple(_scattered(n, nodes, slip) for slip in self.contact.slip_elastic)
        state = ParticleState(
            reference=scene.reference_nodes,
            total_displacement=total.reshape(-1, 2)[scene.node_blocks("displacement")],
            initial_size=self.initial_size, unknowns=unknowns, last_increment=increments,
            contact_slip=slips, material=material, kinematic=kinematic, in_contact=in_contact,
        )  # fmt: skip
        if not checkpoint:
            return state
        baseline = self.plastic_baseline
        imbalance = ()
        if self.relaxation is not None:
            work = fem.Function(scene.unknown_space)
            work.x.array[: self._imbalance.size] = self._imbalance
            work.x.scatter_forward()
            imbalance = tuple(NodalField(name, self._per_node(work.x.array, name))
                              for name in scene.incremental)  # fmt: skip
        return replace(state, plastic_baseline=baseline, imbalance=imbalance, in_contact=None)

    def _per_node(self, array: np.ndarray, name: str) -> np.ndarray:
        """Values of field ``name`` per local geometry node, (n, bs), of a solution-layout array."""
        scene = self.scene
        bs = scene.spaces[name].dofmap.bs
        return array[scene.dof_maps[name]].reshape(-1, bs)[scene.node_blocks(name)]

    def _set_per_node(self, array: np.ndarray, name: str, values: np.ndarray) -> None:
        """Write per-node values of field ``name`` into a solution-layout array."""
        scene = self.scene
        bs = scene.spaces[name].dofmap.bs
        dofs = scene.dof_maps[name].reshape(-1, bs)
        array[dofs[scene.node_blocks(name)]] = np.asarray(values).reshape(-1, bs)

    def restore(self, state: ParticleState, dt: float | None) -> tuple[int, int]:
        """Fill a new epoch from a transferred state; returns the admissibility corrections.

        The plastic measure of the restored history becomes the refinement baseline.
        """
        scene = self.scene
        slices = self.material.history_slices()
        for var in self.material.history:
            values = state.history("material", var.name)
            scene.material_history[:, slices[var.name]] = values.reshape(-1, var.size)
        for h in scene.requirements.kinematic_history:
            scene.history[h.name][:] = state.history("kinematic", h.name).reshape(-1, h.size)
        corrections = self.material.restore_admissible(scene.material_history)
        measure = self.material.plastic_measure(scene.material_history)
        self.plastic_baseline = None if measure is None else measure.reshape(scene.num_cells, -1)
        x = scene.solution.x.array
        step = np.zeros_like(x)
        for name in scene.incremental:
            if state.unknown(name) is not None:
                self._set_per_node(x, name, state.unknown(name))
            if state.increment(name) is not None:
                self._set_per_node(step, name, state.increment(name))
        self.bridge.sync_kinematic_history()  # theta_n from the nodal theta (u-J forms)
        scene.commit_fields()  # pw_n from the transferred pw
        self.predictor = Predictor(scene)
        if state.last_increment and dt is not None:
            self.predictor.step, self.predictor.dt = step, dt
        self.initial_size = state.initial_size
        return corrections

    @property
    def relaxation(self) -> tuple[float, float] | None:
        """(load factor of the last remesh, duration) of the imbalance release, or None."""
        if getattr(self, "_relax_duration", 0.0) <= 0.0:
            return None
        return self._relax_from, self._relax_duration

    def resume(self, state: ParticleState, run) -> None:
        """Fill this epoch from a checkpoint (``particle_state(checkpoint=True)``, ``RunState``)."""
        self.restore(state, run.predictor_dt)
        self.plastic_baseline = state.plastic_baseline
        if run.relaxation is not None:
            scene = self.scene
            full = np.zeros_like(scene.solution.x.array)
            for name in scene.incremental:
                self._set_per_node(full, name, state.imbalance_of(name))
            self._imbalance = full[: self.solver.b.getLocalSize()]
            self._relax_from, self._relax_duration = run.relaxation
        if self.contact is not None:
            self.contact.restore_positions(run.body_offsets, self._contact_slips(state))

    def continue_contact(self, previous: Epoch, state: ParticleState) -> None:
        """Contact history from the previous epoch: body positions, nodal elastic slips."""
        if self.contact is None:
            return
        self.contact.continue_from(previous.contact, self._contact_slips(state))

    def _contact_slips(self, state: ParticleState) -> list[np.ndarray]:
        """Per body, the transferred elastic slip of this epoch's contact nodes."""
        nodes = self.scene.dof_nodes("displacement")[self.contact.nodes]
        return [slip[nodes] for slip in state.contact_slip]

    def total_from_nodes(self, values: np.ndarray) -> np.ndarray:
        """Plain displacement-space array of per-node (n, 2) values."""
        scene = self.scene
        out = np.zeros_like(scene.field_values("displacement"))
        out.reshape(-1, 2)[scene.node_blocks("displacement")] = values
        return out


def _scattered(n: int, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(n,) zeros holding ``values`` at ``rows``."""
    out = np.zeros(n)
    out[rows] = values
    return out


def checkpoint_cloud(epoch: Epoch, total: np.ndarray):
    """The epoch's particles with their checkpoint values, gathered on rank 0 (collective)."""
    state = epoch.particle_state(total, checkpoint=True)
    return gather_cloud(epoch.scene.mesh, epoch.scene.facet_tags, state)


def resume_epoch(case, material, checkpoint, fields: FieldWriter, comm):
    """(The epoch of a checkpoint's cloud, its total displacement) on ``comm``."""
    msh, tags, state = distribute_cloud(checkpoint.cloud, comm)
    tagged = TaggedMesh(msh, tags, dict(checkpoint.run.boundary_ids))
    epoch = Epoch(case, material, tagged, fields, state.reference)
    epoch.resume(state, checkpoint.run)
    return epoch, epoch.total_from_nodes(state.total_displacement)


def initial_node_sizes(epoch: Epoch) -> None:
    """Give each particle of the first epoch its initial mesh size (one gather at set-up)."""
    from gpfem_fenicsx.particles.manager import initial_sizes

    scene = epoch.scene
    cloud = gather_cloud(scene.mesh, scene.facet_tags)
    sizes = initial_sizes(cloud) if cloud is not None else None
    epoch.initial_size = scatter_to_nodes(scene.mesh, cloud, sizes)


@timed("remesh_epoch")
def remesh_epoch(epoch: Epoch, manager, total: np.ndarray, fields: FieldWriter, reason: str,
                 step: int, load_factor: float):  # fmt: skip
    """Gather, remesh on rank 0, distribute: (the new epoch, its total displacement, report).

    ``load_factor``: that of the converged step; the refinement indicator is the plastic
    increment since the last remesh over the nominal interval (``refinement_indicator``).

    Raises ``particles.RemeshError`` (on every rank) when the remesh fails; the old epoch is
    then untouched.
    """
    scene = epoch.scene
    comm = scene.comm
    indicator = manager.refinement_indicator(epoch.plastic_indicator(), load_factor)
    state = replace(epoch.particle_state(total), refinement_indicator=indicator)
    cloud = gather_cloud(scene.mesh, scene.facet_tags, state)
    outcome = None
    if comm.rank == 0:
        from gpfem_fenicsx.particles import RemeshError

        gathered = cloud.state
        bodies = None if epoch.contact is None else epoch.contact.bodies
        in_contact = gathered.in_contact
        if in_contact is None:
            in_contact = np.zeros(cloud.num_points, dtype=bool)
        try:
            cloud, outcome = manager.remesh(cloud, scene.quadrature_points,
                                            gathered.refinement_indicator, in_contact, reason,
                                            step, bodies)  # fmt: skip
        except RemeshError as err:
            outcome = err
    outcome = comm.bcast(outcome, root=0)
    if isinstance(outcome, Exception):
        raise outcome
    manager.record(outcome, step, load_factor)
    coordinates = scene.mesh.ufl_domain().ufl_coordinate_element()
    msh, tags, state = distribute_cloud(cloud if comm.rank == 0 else None, comm, coordinates)
    tagged = TaggedMesh(msh, tags, epoch.tagged_mesh.boundary_ids)
    new = Epoch(epoch.case, epoch.material, tagged, fields, state.reference, epoch.compiler)
    outcome.corrections = new.restore(state, epoch.predictor.dt)
    new.continue_contact(epoch, state)
    return new, new.total_from_nodes(state.total_displacement), outcome
