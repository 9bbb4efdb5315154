"""The driver: the only module that sees every piece (case -> scene -> forms -> solver -> output).

Per converged step of the Updated Lagrangian scheme: reactions from the converged internal
forces, commit the trial history (b^e, J), move the mesh by the increment, accumulate the
total displacement, write the history row (and fields), then start the next increment from a
secant predictor (the last increment scaled to the new step size).  A failed solve discards
the trial state (nothing was committed), halves the step and retries.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from gpfem_fenicsx.compat import MPI, dolfinx

import numpy as np
from dolfinx import fem

from gpfem_fenicsx.case.loader import LoadedCase
from gpfem_fenicsx.constitutive import ConstitutiveBridge
from gpfem_fenicsx.diagnostics import cell_jump_indicator, minimum_angle
from gpfem_fenicsx.formulations import get_formulation
from gpfem_fenicsx.geometry import build_mesh
from gpfem_fenicsx.materials import bind
from gpfem_fenicsx.output.fields import FieldWriter
from gpfem_fenicsx.output.log import get_logger
from gpfem_fenicsx.output.plots import plot_history, plot_mesh_field
from gpfem_fenicsx.output.writers import HistoryWriter, write_case, write_summary
from gpfem_fenicsx.scene import Scene
from gpfem_fenicsx.solver import GaveUp, NonlinearSolver, StepController, petsc_options

EXIT_OK, EXIT_INVALID, EXIT_GAVE_UP = 0, 2, 3


@dataclass
class RunResult:
    """What a run produced."""

    exit_code: int
    summary: dict
    history: list[dict] = field(default_factory=list)


def build_problem(case, comm=MPI.COMM_WORLD):
    """Scene, formulation and constitutive bridge for a validated case (no solver)."""
    material = bind(case.material)
    formulation_cls = get_formulation(case.formulation)
    scene = Scene(
        build_mesh(case.geometry, case.mesh, comm), case, formulation_cls.requirements, material
    )
    formulation = formulation_cls(scene)
    bridge = ConstitutiveBridge(
        scene, material, formulation.kinematic_input, formulation.history_update,
        formulation.cauchy_divisor,
    )  # fmt: skip
    return scene, formulation, bridge


class _DerivedColumns:
    """``output.columns``: expressions of a history row, compiled at the first row."""

    def __init__(self, case):
        self.case = case
        self._compiled = None

    def __call__(self, row: dict) -> dict:
        if not self.case.output.columns:
            return {}
        if self._compiled is None:
            from gpfem_fenicsx.case.expressions import CompiledExpression, namespace

            names = namespace(self.case)
            self._compiled = {
                name: CompiledExpression(f"output.columns.{name}", text, names, tuple(row))
                for name, text in self.case.output.columns.items()
            }
        return {name: float(expr(**row)) for name, expr in self._compiled.items()}


class _Predictor:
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
        x = self.scene.solution.x.array
        base = np.where(self._incremental, 0.0, self.converged)
        self.extrapolated = extrapolate and self.step is not None
        x[:] = base + self.step * (dt / self.dt) if self.extrapolated else base

    def accept(self, dt: float) -> None:
        x = self.scene.solution.x.array
        self.step = np.where(self._incremental, x, x - self.converged)
        self.converged = np.where(self._incremental, 0.0, x)
        self.dt = dt


class _Recorder:
    """Reactions, probes and field output for the current scene."""

    def __init__(self, scene: Scene, bridge: ConstitutiveBridge, out_dir: Path, formulation,
                 contact=None):  # fmt: skip
        case = scene.case
        self.scene = scene
        self.bridge = bridge
        self.contact = contact
        # the formulation's mean-stress field replaces the kernel's mean in the output stress
        self._mean_field = None
        if formulation.mean_stress_field is not None:
            self._mean_field = fem.Expression(
                scene.parts[formulation.mean_stress_field], scene.quadrature_points
            )
        self.labels = ("r", "z") if scene.axisymmetric else ("x", "y")
        to_solution = scene.dof_maps["displacement"]
        self.reaction_dofs = {
            b: [to_solution[scene.boundary_dofs(b, c)] for c in (0, 1)]
            for b in case.output.reactions
        }
        self.probe_dofs = {
            b: [scene.boundary_dofs(b, c) for c in (0, 1)] for b in case.output.probes
        }
        self.point_dofs = {
            p.name: scene.nearest_node_dofs(p.x, p.y) for p in case.output.point_probes
        }
        self.fields = FieldWriter(out_dir / "fields", scene.comm)

    def reactions(self, solver: NonlinearSolver) -> dict[str, float]:
        """Reaction force on each listed boundary and each rigid body (N/m or N/rad)."""
        out = {}
        if self.contact is not None:  # force of each rigid body on the soil
            x = self.scene.solution.x.array
            for name, force in self.contact.body_forces(x).items():
                for label, value in zip(self.labels, force):
                    out[f"reaction_{name}_{label}"] = self.scene.comm.allreduce(float(value))
        if not self.reaction_dofs:
            return out
        vec = solver.internal_force()
        local = vec.array_r
        for b, per_comp in self.reaction_dofs.items():
            for label, dofs in zip(self.labels, per_comp):
                out[f"reaction_{b}_{label}"] = self.scene.comm.allreduce(float(local[dofs].sum()))
        vec.destroy()
        return out

    def probes(self, total: np.ndarray) -> dict[str, float]:
        """Mean total displacement of each listed boundary (m)."""
        comm, out = self.scene.comm, {}
        for b, per_comp in self.probe_dofs.items():
            for label, dofs in zip(self.labels, per_comp):
                s = comm.allreduce(float(total[dofs].sum()))
                n = comm.allreduce(int(dofs.size))
                out[f"u_{b}_{label}"] = s / max(n, 1)
        for name, dofs in self.point_dofs.items():
            for label, c in zip(self.labels, (0, 1)):
                value = float(total[dofs[c]]) if dofs is not None else 0.0
                out[f"u_{name}_{label}"] = comm.allreduce(value)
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
        if scene.comm.rank == 0:
            plot_mesh_field(gathered, name.replace("_", " "), path, title=scene.case.name)

    def write_fields(self, t: float, total: np.ndarray) -> None:
        """Displacement (P1) and cell averages of stress and state.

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
        mean = (sigma[:, 0] + sigma[:, 1] + sigma[:, 3]) / 3.0
        dev = tensor - mean[:, None, None] * np.eye(3)
        von_mises = np.sqrt(1.5 * np.einsum("cij,cij->c", dev, dev))
        cell = {"cauchy_stress": tensor, "volume_ratio": J, "mean_stress": mean,
                "von_mises_stress": von_mises}  # fmt: skip
        for name, values in self.bridge.material.scalar_state(scene.material_history).items():
            cell[name] = values.reshape(scene.num_cells, npts).mean(axis=1)
        nodal = {"displacement": (total, (2,))}
        for name, space in scene.spaces.items():
            if name != "displacement":
                nodal[name] = (scene.field_values(name), space.value_shape)
                cell.pop(name, None)  # the nodal unknown (u-p: mean_stress) takes the name
        self.fields.write(scene.mesh, t, nodal=nodal, cell=cell)


def run_case(loaded: LoadedCase, out_dir: Path, comm=MPI.COMM_WORLD) -> RunResult:
    """Run a validated case, writing everything to ``out_dir``; never raises on solver failure."""
    log = get_logger()
    case = loaded.case
    rank = comm.rank
    wall0 = time.perf_counter()
    out_dir = Path(out_dir)
    if rank == 0:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "plots").mkdir(exist_ok=True)
    comm.barrier()
    write_case(out_dir / "case.toml", case, loaded.source, rank)

    scene, formulation, bridge = build_problem(case, comm)
    residual = fem.form(formulation.residual)
    jacobian = fem.form(formulation.jacobian)
    options = petsc_options(case.solver, atol=case.solver.atol * scene.force_scale)
    contact = None
    if case.contact.bodies:  # no contact terms at all without a body
        from gpfem_fenicsx.contact.nodal import NodalContact

        contact = NodalContact(scene, case.contact, case.material.reference_modulus)
    solver = NonlinearSolver(residual, jacobian, scene.solution, scene.bcs, bridge.update,
                             options, scene.stiffness_scale, contact)  # fmt: skip
    bridge.update()  # stress of the initial state
    if formulation.mean_stress_field is not None:  # start p at the initial mean stress
        tau0 = bridge.kirchhoff_stress
        mean0 = (tau0[:, 0] + tau0[:, 1] + tau0[:, 3]) / 3.0
        p0 = comm.allreduce(float(mean0.sum()), op=MPI.SUM) / comm.allreduce(mean0.size)
        scene.solution.x.array[scene.dof_maps[formulation.mean_stress_field]] = p0
    predictor = _Predictor(scene)
    recorder = _Recorder(scene, bridge, out_dir, formulation, contact)
    history = HistoryWriter(out_dir / "history.csv", rank)
    setup_time = time.perf_counter() - wall0
    log.info(
        f"{case.name}: {case.analysis}, formulation {case.formulation}, "
        f"material {case.material.model}; "
        f"{scene.num_global_cells()} cells, {scene.num_nodes()} nodes, {scene.num_dofs()} dofs, "
        f"{comm.size} rank(s); set-up {setup_time:.2f} s"
    )

    total = np.zeros_like(scene.field_values("displacement"))
    columns = _DerivedColumns(case)
    stepping = StepController(case.loading.steps, case.loading.max_cuts, case.loading.growth)
    every = case.output.fields_every
    recorder.write_fields(0.0, total)
    step, iterations, solve_time, status, exit_code = 0, 0, 0.0, "completed", EXIT_OK
    cuts_before = 0
    message = ""
    try:
        while not stepping.done:
            dt = stepping.next_increment()
            t_old, t_new = stepping.t, stepping.t + dt
            scene.set_load_step(t_old, t_new)
            bridge.set_time_increment(dt)
            if contact is not None:
                contact.begin_step(t_new)
            predictor.guess(dt)
            tic = time.perf_counter()
            report = solver.solve()
            if not report.converged and report.iterations == 0 and predictor.extrapolated:
                # the extrapolated guess itself failed (kernel): retry from the converged state
                predictor.guess(dt, extrapolate=False)
                report = solver.solve()
            elapsed = time.perf_counter() - tic
            solve_time += elapsed
            iterations += report.iterations
            if not report.converged:
                why = ""
                if bridge.failed_points:
                    cell, f_bad = bridge.failed_at
                    xc = scene.cell_centroid.x.array.reshape(-1, 2)[cell]
                    det = (f_bad[0] * f_bad[3] - f_bad[1] * f_bad[2]) * f_bad[4]
                    why = (f"; kernel failed at {bridge.failed_points} point(s), e.g. cell at "
                           f"({xc[0]:.4g}, {xc[1]:.4g}), det f = {det:.3g}")  # fmt: skip
                log.info(
                    f"  step {step + 1}: t = {t_new:.5g} not converged ({report.reason_name} after "
                    f"{report.iterations} iterations{why}); cutting the step to {dt / 2:.3g}"
                )
                cuts_before += 1
                stepping.reject()
                continue
            reactions = recorder.reactions(solver)
            bridge.commit()
            if contact is not None:
                contact.commit()
            increment = scene.field_values("displacement")
            scene.move_mesh(increment)
            total += increment
            predictor.accept(dt)
            stepping.accept(dt)
            step += 1
            row = {
                "step": step,
                "time": stepping.t,
                "imposed_displacement": scene.imposed_displacement(stepping.t),
                **reactions,
                **recorder.probes(total),
                "newton_iterations": report.iterations,
                "residual_evaluations": report.residual_evaluations,
                "cutbacks": cuts_before,
                "step_wall_time": elapsed,
                "nodes": scene.num_nodes(),
                "cells": scene.num_global_cells(),
                "remeshed": 0,
                "min_angle": minimum_angle(scene.mesh),
            }
            row.update(columns(row))
            cuts_before = 0
            history.write(row)
            if (every and step % every == 0) or stepping.done:
                recorder.write_fields(stepping.t, total)
            log.info(
                f"  step {step:4d}  t = {stepping.t:.4f}  dt = {dt:.3g}"
                f"  newton {report.iterations:2d}"
                f"  |R| = {report.residual_norm:.2e}  {elapsed:.2f} s"
            )
            if row["min_angle"] < case.output.stop_min_angle:
                status = "distorted"
                message = (f"smallest cell angle {row['min_angle']:.2f} deg < "
                           f"{case.output.stop_min_angle} at t = {stepping.t:.5g}")  # fmt: skip
                log.info(f"mesh distorted: {message}; stopping (no remeshing)")
                if not (every and step % every == 0):
                    recorder.write_fields(stepping.t, total)
                break
    except GaveUp as err:
        status, exit_code, message = "gave_up", EXIT_GAVE_UP, str(err)
        log.info(f"solver gave up: {err}; results up to t = {stepping.t:.5g} are kept in {out_dir}")
        if step == 0 or (every and step % every != 0):
            recorder.write_fields(stepping.t, total)
    finally:
        recorder.fields.close()
        history.close()
        solver.destroy()
    if case.output.plots and step > 0:
        recorder.plot_state(out_dir / "plots" / "deformed_mesh.png")

    wall = time.perf_counter() - wall0
    summary = {
        "case": case.name,
        "status": status,
        "exit_code": exit_code,
        "message": message,
        "analysis": case.analysis,
        "formulation": case.formulation,
        "material": case.material.model,
        "final_time": stepping.t,
        "steps": step,
        "newton_iterations": iterations,
        "newton_iterations_per_step": iterations / step if step else None,
        "cutbacks": stepping.total_cuts,
        "remeshes": 0,
        "wall_time": wall,
        "setup_time": setup_time,
        "solve_time": solve_time,
        "kernel_evaluations": bridge.evaluations,
        "dofs": scene.num_dofs(),
        "cells": scene.num_global_cells(),
        "nodes": scene.num_nodes(),
        "ranks": comm.size,
        "dolfinx": dolfinx.__version__,
    }
    if history.rows:
        summary["final"] = {k: v for k, v in history.rows[-1].items() if isinstance(v, float)}
        summary["pressure_oscillation"] = recorder.pressure_oscillation()
    if loaded.results is not None and history.rows:
        summary.update(loaded.results(case, history.rows))
    if loaded.reference is not None and exit_code == EXIT_OK:
        summary["reference"] = loaded.reference(case, history.rows)
        ref = summary["reference"]
        log.info(
            f"{ref.get('quantity', 'result')}: computed {ref['computed']:.10g}, reference "
            f"{ref['reference']:.10g}, relative error {ref['relative_error']:.3e}"
        )
    write_summary(out_dir / "summary.json", summary, rank)
    if rank == 0 and case.output.plots and history.rows:
        _plot(case, history.rows, out_dir)
    log.info(
        f"{status}: {step} steps, {iterations} Newton iterations, {stepping.total_cuts} cut-backs, "
        f"{wall:.2f} s; results in {out_dir}"
    )
    return RunResult(exit_code, summary, history.rows)


def _plot(case, rows, out_dir: Path) -> None:
    reaction_cols = [k for k in rows[0] if k.startswith("reaction_")]
    if "displacement" in rows[0] and "force" in rows[0]:  # load-displacement curve
        plot_history(rows, "displacement", ["force"], out_dir / "plots" / "load_displacement.png",
                     title=case.name)  # fmt: skip
    if reaction_cols:
        path = out_dir / "plots" / "reactions.png"
        plot_history(rows, "imposed_displacement", reaction_cols, path,
                     title=case.name)  # fmt: skip
    plot_history(rows, "step", ["newton_iterations"], out_dir / "plots" / "newton_iterations.png",
                 title=case.name)  # fmt: skip
