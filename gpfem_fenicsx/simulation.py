"""The driver: the only module that sees every piece (case -> scene -> forms -> solver -> output).

Per converged step of the Updated Lagrangian scheme: reactions from the converged internal
forces, commit the trial history (b^e, J), move the mesh by the increment, accumulate the
total displacement, write the history row (and fields), then start the next increment from a
secant predictor (the last increment scaled to the new step size).  A failed solve discards
the trial state (nothing was committed), halves the step and retries.
"""

from __future__ import annotations

import dataclasses
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from gpfem_fenicsx.compat import MPI, dolfinx

import numpy as np

from gpfem_fenicsx import timing
from gpfem_fenicsx.case.loader import LoadedCase
from gpfem_fenicsx.diagnostics import minimum_angle, minimum_shape_quality
from gpfem_fenicsx.geometry import build_mesh
from gpfem_fenicsx.materials import bind
from gpfem_fenicsx.output.checkpoint import CHECKPOINT
from gpfem_fenicsx.output.fields import FieldWriter
from gpfem_fenicsx.output.log import Progress, format_duration, get_logger
from gpfem_fenicsx.output.plots import body_force_figure, force_unit, plot_history, write
from gpfem_fenicsx.output.writers import HistoryWriter, read_run_id, write_case, write_summary
from gpfem_fenicsx.run_state import ManagerCounters, RunState, StepperState
from gpfem_fenicsx.solver import GaveUp, StepController

EXIT_OK, EXIT_INVALID, EXIT_GAVE_UP = 0, 2, 3
#: a run stopped by SIGTERM / SIGINT between steps (128 + SIGINT, as a shell reports it)
EXIT_INTERRUPTED = 130


@dataclass
class RunResult:
    """What a run produced."""

    exit_code: int
    summary: dict
    history: list[dict] = field(default_factory=list)


def build_problem(case, comm=MPI.COMM_WORLD):
    """Scene, formulation and constitutive bridge for a validated case (no solver)."""
    from gpfem_fenicsx.epoch import compose

    return compose(case, bind(case.material), build_mesh(case.geometry, case.mesh, comm))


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
                for name, text in self._computable().items()
            }
        return {name: float(expr(**row)) for name, expr in self._compiled.items()}

    def _computable(self) -> dict[str, str]:
        """The columns this run can compute.

        A column of a probe's pore pressure (``pw_<probe>``) is left out, with a warning,
        when the formulation has none: a case written for a hydro form (the CPT's
        q_t = q_c + (1 - a) u_2) then runs with a total-stress form too.
        """
        import ast

        from gpfem_fenicsx.case.schema import HYDRO_FORMULATIONS

        case = self.case
        if case.formulation in HYDRO_FORMULATIONS:
            return dict(case.output.columns)
        probes = {f"pw_{p.name}" for p in (*case.output.tool_probes, *case.output.point_probes)}
        out = {}
        for name, text in case.output.columns.items():
            try:
                used = {n.id for n in ast.walk(ast.parse(text, mode="eval"))
                        if isinstance(n, ast.Name)}  # fmt: skip
            except SyntaxError:
                used = set()
            missing = sorted(used & probes)
            if missing:
                get_logger().info(f"  output.columns.{name} is not written: it uses "
                                  f"{', '.join(missing)} and formulation {case.formulation} "
                                  "has no pore pressure")  # fmt: skip
                continue
            out[name] = text
        return out


def _remesh_settings(case, initial_nodes: int):
    """The particle manager's settings; ``max_nodes`` 0 means 4x the initial particles."""
    from gpfem_fenicsx.particles import RemeshSettings

    return RemeshSettings.of(case.remeshing, initial_nodes, 1.0 / case.loading.total_steps)


def _solve(solver, contact, case, scene, max_corrections: int = 10):
    """One step's Newton solve.

    With ``contact.active_set = fixed`` the contact set is held during each solve and
    corrected between solves until it no longer changes (at most ``max_corrections``).
    """
    if contact is None or case.contact.active_set == "newton":
        return solver.solve()
    x = scene.solution.x.array
    contact.freeze_active_set(x, growing=case.contact.active_set == "growing")
    iterations = evaluations = 0
    try:
        for _ in range(max_corrections):
            report = solver.solve()
            iterations += report.iterations
            evaluations += report.residual_evaluations
            if not report.converged:
                break
            if scene.comm.allreduce(contact.update_active_set(x)) == 0:
                break
        else:
            report = dataclasses.replace(report, converged=False, reason_name="ACTIVE_SET_CYCLING")
    finally:
        contact.release_active_set()
    return dataclasses.replace(report, iterations=iterations, residual_evaluations=evaluations)


def _failure_reason(epoch) -> str:
    bridge, scene = epoch.bridge, epoch.scene
    failed = scene.comm.allreduce(bridge.failed_points)  # collective: every rank takes a branch
    if failed and not bridge.failed_points:
        return f"; kernel failed at {failed} point(s) on other ranks"
    if not failed:
        peaks = epoch.residual_peaks()
        return "; largest residual: " + ", ".join(
            f"{name} {v:.3g} at ({x:.4g}, {y:.4g})" for name, (v, x, y) in peaks.items()
        )
    cell, f_bad = bridge.failed_at
    xc = scene.cell_centroid.x.array.reshape(-1, 2)[cell]
    det = (f_bad[0] * f_bad[3] - f_bad[1] * f_bad[2]) * f_bad[4]
    return (f"; kernel failed at {bridge.failed_points} point(s), e.g. cell at "
            f"({xc[0]:.4g}, {xc[1]:.4g}), det f = {det:.3g}")  # fmt: skip


def run_case(loaded: LoadedCase, out_dir: Path, comm=MPI.COMM_WORLD,
             resume: bool = False) -> RunResult:  # fmt: skip
    """Run a validated case, writing everything to ``out_dir``; never raises on solver failure.

    ``resume``: go on from ``out_dir/checkpoint.h5`` (``output.checkpoint_every``): the mesh,
    particle and Gauss-point state, load factor and counters of the step it was written at;
    history.csv and the field series keep what was written up to that step.

    Raises:
        CheckpointError: ``resume`` without a readable checkpoint (nothing is written).
    """
    driver = Driver(loaded, Path(out_dir), comm, resume)
    stop = _StopRequest()
    finished = False  # the loop ended normally (or gave up): the final state is gathered
    try:
        while not driver.stepping.done:
            if stop.agreed(comm):  # a batch system's SIGTERM, or Ctrl-C: end cleanly
                driver.stop_early("interrupted", EXIT_INTERRUPTED,
                                  f"stopped by signal {stop.signal} at t = {driver.stepping.t:.6g}")
                break
            solved = driver.solve_step()
            if solved is None:  # not converged: the step was cut
                continue
            angle, remeshed = driver.accept(solved)
            if driver.record(solved, angle, remeshed):  # the mesh is too distorted to go on
                break
        finished = True
    except GaveUp as err:
        finished = True
        driver.stop_early("gave_up", EXIT_GAVE_UP, str(err), gave_up=True)
    finally:
        stop.restore()
        driver.close(finished)
    return driver.finish()


@dataclass
class _Solved:
    """A converged step before it is accepted."""

    report: object
    dt: float
    elapsed: float
    reactions: dict
    contact: object = None  # the step's contact.ContactReport (None without bodies)


class Driver:
    """One run: set-up, then step, accept, remesh and record; ``finish`` writes the summary.

    Its counters and positions at the last converged step are ``converged_state()``, the
    ``RunState`` a checkpoint stores and a resumed run starts from.
    """

    def __init__(self, loaded: LoadedCase, out_dir: Path, comm, resume: bool):
        from gpfem_fenicsx.output.checkpoint import load_checkpoint

        self.log = log = get_logger()
        self.loaded, self.out_dir, self.comm = loaded, out_dir, comm
        self.case = case = loaded.case
        self.rank = comm.rank
        self.wall0 = time.perf_counter()
        timing.reset()
        timing.begin("setup")
        log.info(f"{case.name}: setting up (mesh, forms, material kernel; the first run on a "
                 "machine compiles them, later runs read them from the cache)")  # fmt: skip
        self.checkpoint = load_checkpoint(out_dir / CHECKPOINT, comm) if resume else None
        run = self.checkpoint.run if self.checkpoint else None
        self._open(run)
        timing.end()
        self.setup_time = time.perf_counter() - self.wall0
        scene = self.epoch.scene
        #: particles and cells of the first mesh (a resumed run's, from its checkpoint)
        self.initial_nodes = run.initial_nodes if run else scene.num_nodes()
        self.initial_cells = run.initial_cells if run else scene.num_global_cells()
        log.info(
            f"{case.name}: {case.analysis}, formulation {case.formulation}, "
            f"material {case.material.model}; "
            f"{scene.num_global_cells()} cells, {scene.num_nodes()} nodes, "
            f"{scene.num_dofs()} dofs, {comm.size} rank(s); set-up {self.setup_time:.2f} s"
            + (f"; remeshing ({case.remeshing.mapping} mapping)" if self.manager else "")
            + (f"; resumed at step {run.step}, t = {run.load_factor:.6g}" if run else "")
        )
        self.columns = _DerivedColumns(case)
        self.stepping = StepController(case.loading.total_steps, case.loading.max_cuts,
                                       case.loading.growth)  # fmt: skip
        self.step, self.iterations, self.solve_time = 0, 0, 0.0
        self.status, self.exit_code, self.message = "completed", EXIT_OK, ""
        self.cuts_before, self.remeshes, self.remesh_time = 0, 0, 0.0
        #: the step whose converged state was remeshed after a failed step (once per state),
        #: and whether the next history row is the first after such a remesh
        self._failure_remeshed_at, self._remeshed_before = -1, 0
        self.imbalances: list[float] = []
        self.step_size_warnings: list[str] = []
        self.written_at = 0
        if run is None:
            self.total = np.zeros_like(scene.field_values("displacement"))
            self.epoch.recorder.write_fields(0.0, self.total)
        else:
            self._restore_counters(run)
        self.snapshot = None
        self.checkpoint_at = self.step if run is not None else -1
        self.run_state = None  # the state at the last converged step (for a checkpoint)
        self.progress = Progress(self.stepping.t, time.perf_counter())

    def _open(self, run: RunState | None) -> None:
        """Run id, case.toml, field series, first epoch, particle manager and history."""
        from gpfem_fenicsx.epoch import Epoch, initial_node_sizes, resume_epoch
        from gpfem_fenicsx.output.checkpoint import CheckpointError

        case, comm, out_dir, loaded = self.case, self.comm, self.out_dir, self.loaded
        if run is not None:
            self.run_id = run.run_id
            if self.run_id != read_run_id(out_dir / "case.toml"):
                here = out_dir / "case.toml"
                raise CheckpointError(f"{out_dir / CHECKPOINT} belongs to another run than "
                                      f"the one in {here} (the run ids differ)")  # fmt: skip
        else:
            self.run_id = comm.bcast(uuid.uuid4().hex if self.rank == 0 else None, root=0)
        if self.rank == 0:
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / "plots").mkdir(exist_ok=True)
        comm.barrier()
        write_case(out_dir / "case.toml", case, loaded.script or loaded.source, self.rank,
                   self.run_id)  # fmt: skip
        material = bind(case.material)
        if run is None:
            self.fields = FieldWriter(out_dir / "fields", comm)
            tagged = build_mesh(case.geometry, case.mesh, comm)
            self.epoch = Epoch(case, material, tagged, self.fields)
            self.epoch.start_from_initial_state()
            self.boundary_ids = dict(tagged.boundary_ids)
        else:
            self.fields = FieldWriter(out_dir / "fields", comm, resume_until=run.load_factor,
                                      name=f"solution_r{run.step}")  # fmt: skip
            self.epoch, self.total = resume_epoch(case, material, self.checkpoint, self.fields,
                                                  comm)  # fmt: skip
            self.boundary_ids = dict(run.boundary_ids)
        self.manager = None
        if case.remeshing.enabled:  # no particle manager (and no gmsh after set-up) otherwise
            from gpfem_fenicsx.particles import ParticleManager

            nodes = run.initial_nodes if run else self.epoch.scene.num_nodes()
            self.manager = ParticleManager(_remesh_settings(case, nodes))
            if run is None:
                initial_node_sizes(self.epoch)
            elif run.particle_manager is not None:
                run.particle_manager.apply(self.manager)
        self.history = HistoryWriter(out_dir / "history.csv", self.rank)
        if run is not None:
            self.history.resume(_history_until(out_dir / "history.csv", run.step))

    def _restore_counters(self, run: RunState) -> None:
        """The load stepping and counters of the checkpoint's step."""
        self.stepping.restore(dataclasses.asdict(run.stepping))
        self.step, self.iterations, self.solve_time = (run.step, run.newton_iterations,
                                                       run.solve_time)  # fmt: skip
        self.remeshes, self.remesh_time = run.remeshes, run.remesh_time
        self.imbalances = list(run.imbalances)
        self.written_at = self.step  # the fields of the checkpoint's step are in the series
        self.wall0 -= run.wall_time
        self.setup_time = run.setup_time

    def converged_state(self) -> RunState:
        """The driver's state at the last converged step."""
        epoch, manager = self.epoch, self.manager
        contact, relaxation = epoch.contact, epoch.relaxation
        return RunState(
            run_id=self.run_id, step=self.step, load_factor=self.stepping.t,
            stepping=StepperState(**self.stepping.state()),
            newton_iterations=self.iterations, solve_time=self.solve_time,
            remeshes=self.remeshes, remesh_time=self.remesh_time,
            imbalances=tuple(float(v) for v in self.imbalances),
            predictor_dt=epoch.predictor.dt,
            relaxation=None if relaxation is None else tuple(float(v) for v in relaxation),
            body_offsets=(tuple(tuple(float(c) for c in o) for o in contact.bodies.previous_offsets)
                          if contact is not None else ()),
            particle_manager=ManagerCounters.of(manager) if manager is not None else None,
            boundary_ids=dict(self.boundary_ids), initial_nodes=self.initial_nodes,
            initial_cells=self.initial_cells,
            setup_time=self.setup_time,
        )  # fmt: skip

    def save_state(self) -> None:
        """Checkpoint of the last converged step (collective)."""
        from gpfem_fenicsx.epoch import checkpoint_cloud
        from gpfem_fenicsx.output.checkpoint import save_checkpoint

        with timing.timed("output"):
            x = self.epoch.scene.solution.x.array
            kept = x.copy()
            x[:] = self.epoch.predictor.converged  # a failed solve leaves its last iterate in x
            try:
                cloud = checkpoint_cloud(self.epoch, self.total)
            finally:
                x[:] = kept
            nodes = cloud.num_points if cloud is not None else None
            state = dataclasses.replace(self.run_state, nodes_in_cloud=nodes,
                                        wall_time=time.perf_counter() - self.wall0)  # fmt: skip
            save_checkpoint(self.out_dir / CHECKPOINT, cloud, state, self.rank)

    def solve_step(self) -> _Solved | None:
        """Solve the next load step; None (the step cut) if Newton did not converge."""
        case, epoch = self.case, self.epoch
        scene, bridge, solver, contact = epoch.scene, epoch.bridge, epoch.solver, epoch.contact
        predictor = epoch.predictor
        dt = self.stepping.next_increment()
        t_new = self.stepping.t + dt
        epoch.set_load_step(self.stepping.t, t_new)
        bridge.set_time_increment(dt)
        if contact is not None:
            contact.begin_step(t_new)
        epoch.set_relaxation(t_new)
        predictor.guess(dt)
        tic = time.perf_counter()
        report = _solve(solver, contact, case, scene)
        if not report.converged and report.iterations == 0 and predictor.extrapolated:
            # the extrapolated guess itself failed (kernel): retry from the converged state
            predictor.guess(dt, extrapolate=False)
            report = _solve(solver, contact, case, scene)
        elapsed = time.perf_counter() - tic
        self.solve_time += elapsed
        self.iterations += report.iterations
        if not report.converged:
            self.log.info(
                f"  step {self.step + 1}: t = {t_new:.5g} not converged ({report.reason_name} "
                f"after {report.iterations} iterations{_failure_reason(epoch)}); "
                f"cutting the step to {dt / 2:.3g}"
            )
            self.cuts_before += 1
            try:
                self.stepping.reject()
            except GaveUp:
                if not self.remesh_after_failure():
                    raise
            return None
        contact_report = None if contact is None else contact.report(scene.solution.x.array)
        reactions = epoch.recorder.reactions(solver, contact_report)
        if case.loading.max_plastic_increment > 0.0:
            _check_step_size(case, self.comm, bridge, self.step + 1, t_new,
                             self.step_size_warnings)  # fmt: skip
        return _Solved(report, dt, elapsed, reactions, contact_report)

    def remesh_after_failure(self) -> bool:
        """Remesh the last converged state once when its step fails at the smallest size.

        A cell the step must squash (a sliver beside a footing's corner) can leave Newton no
        descent at any step size while the distortion triggers have not fired; the new mesh
        of the same state is tried again from the nominal step.  False (the run gives up)
        without remeshing, when this state was remeshed already, or when the remesh fails.
        """
        if self.manager is None or self._failure_remeshed_at == self.step:
            return False
        self._failure_remeshed_at = self.step
        epoch, t = self.epoch, self.stepping.t
        epoch.predictor.guess(0.0, extrapolate=False)  # the converged state, not the failed one
        epoch.set_load_step(t, t)
        if epoch.contact is not None:
            epoch.contact.begin_step(t)
        self.log.info(f"  step {self.step + 1} failed at the smallest step: remeshing the "
                      f"state of t = {t:.5g} and trying again")  # fmt: skip
        _, remeshed = self.remesh("failed step", minimum_angle(epoch.scene.mesh))
        if not remeshed:
            return False
        self._remeshed_before = 1
        self.stepping.restart()
        return True

    def accept(self, solved: _Solved) -> tuple[float, int]:
        """Commit the converged step, move the particles, remesh if due: (min angle, remeshed)."""
        epoch, dt = self.epoch, solved.dt
        scene = epoch.scene
        epoch.bridge.commit()
        scene.commit_fields()
        if epoch.contact is not None:
            epoch.contact.commit(solved.contact)
        increment = scene.field_values("displacement")
        scene.move_mesh(increment)
        self.total += increment
        epoch.predictor.accept(dt)
        self.stepping.accept(dt)
        self.step += 1
        angle = minimum_angle(scene.mesh)
        reason = None
        if self.manager is not None and not self.stepping.done:
            quality = minimum_shape_quality(scene.mesh) if self.case.remeshing.min_quality else 1.0
            reason = self.manager.due(self.step, angle, quality)
        if reason is None:
            return angle, 0
        return self.remesh(reason, angle)

    def remesh(self, reason: str, angle: float) -> tuple[float, int]:
        """Remesh the particles into a new epoch: (its min angle, 1), or (angle, 0) if it fails."""
        from gpfem_fenicsx.epoch import remesh_epoch
        from gpfem_fenicsx.particles import RemeshError

        tic = time.perf_counter()
        try:
            new_epoch, new_total, info = remesh_epoch(self.epoch, self.manager, self.total,
                                                      self.fields, reason, self.step,
                                                      self.stepping.t)  # fmt: skip
        except RemeshError as err:
            self.log.info(f"  remesh after step {self.step} failed ({err}); keeping the mesh")
            self.manager.record(None, self.step, self.stepping.t)
            self.remesh_time += time.perf_counter() - tic
            return angle, 0
        case = self.case
        imbalance = new_epoch.start_relaxation(
            self.stepping.t, case.remeshing.relaxation_steps / case.loading.total_steps)
        self.imbalances.append(imbalance)
        self.epoch.destroy()
        self.epoch, self.total = new_epoch, new_total
        self.remeshes += 1
        corrected = info.corrections[0]
        where = new_epoch.imbalance_location()
        self.log.info(
            f"  {info.line()}; imbalance {imbalance:.2e} E L, largest at "
            f"({where[0]:.3g}, {where[1]:.3g})"
            + (f", {corrected} state(s) returned to the yield surface" if corrected else "")
        )
        self.remesh_time += time.perf_counter() - tic
        return minimum_angle(new_epoch.scene.mesh), 1

    def record(self, solved: _Solved, angle: float, remeshed: int) -> bool:
        """History row, fields, checkpoint and log line of a step; True if it is distorted."""
        case, epoch, stepping, step = self.case, self.epoch, self.stepping, self.step
        scene, report = epoch.scene, solved.report
        row = {
            "step": step,
            "load_factor": stepping.t,
            **({"physical_time": case.loading.physical_time(stepping.t)}
               if case.loading.schedule else {}),
            "imposed_displacement": scene.imposed_displacement(stepping.t),
            **solved.reactions,
            **epoch.recorder.probes(self.total),
            "newton_iterations": report.iterations,
            "residual_evaluations": report.residual_evaluations,
            "cutbacks": self.cuts_before,
            "step_wall_time": solved.elapsed,
            "nodes": scene.num_nodes(),
            "cells": scene.num_global_cells(),
            "remeshed": remeshed or self._remeshed_before,
            "remesh_imbalance": self.imbalances[-1] if remeshed or self._remeshed_before else 0.0,
            "min_angle": angle,
        }  # fmt: skip
        row.update(self.columns(row))
        self.cuts_before = self._remeshed_before = 0
        with timing.timed("output"):
            self.history.write(row)
        every, checkpoint_every = case.output.fields_every, case.output.checkpoint_every
        if (every and step % every == 0) or stepping.done:
            epoch.recorder.write_fields(stepping.t, self.total)
            self.written_at = step
        self.run_state = self.converged_state()
        distorted = angle < case.output.stop_min_angle
        if checkpoint_every and step % checkpoint_every == 0 and not distorted:
            self.save_state()
            self.checkpoint_at = step
        left = self.progress.remaining(stepping.t, time.perf_counter())
        self.log.info(
            f"  step {step:4d}  t = {stepping.t:.4f}  dt = {solved.dt:.3g}"
            f"  newton {report.iterations:2d}"
            f"  {_residual_text(report)}  {solved.elapsed:.2f} s"
            + (f"  (about {format_duration(left)} left)" if not stepping.done else "")
        )
        if distorted:
            self.status = "distorted"
            self.message = (f"smallest cell angle {angle:.2f} deg < "
                            f"{case.output.stop_min_angle} at t = {stepping.t:.5g}")  # fmt: skip
            self.log.info(f"mesh distorted: {self.message}; stopping"
                          + ("" if self.manager else " (no remeshing)"))  # fmt: skip
            if checkpoint_every and self.checkpoint_at > 0:
                self.log.info(f"  the checkpoint of step {self.checkpoint_at} is kept: a "
                              "distorted mesh is no state to go on from")  # fmt: skip
            self._write_last_fields()
        return distorted

    def _write_last_fields(self, also_at_start: bool = False) -> None:
        """The fields of the last converged step, unless the series has them already."""
        if self.written_at != self.step or (also_at_start and self.step == 0):
            self.epoch.recorder.write_fields(self.stepping.t, self.total)
            self.written_at = self.step

    def stop_early(self, status: str, exit_code: int, message: str,
                   gave_up: bool = False) -> None:  # fmt: skip
        """End at the last converged step: interrupted by a signal, or the solver gave up."""
        self.status, self.exit_code, self.message = status, exit_code, message
        if gave_up:
            self.log.info(f"solver gave up: {message}; results up to t = "
                          f"{self.stepping.t:.5g} are kept in {self.out_dir}")  # fmt: skip
        else:
            self.log.info(f"{message}; results up to it are kept in {self.out_dir}")
        self._write_last_fields(also_at_start=True)

    def close(self, finished: bool) -> None:
        """Checkpoint where an early stop left the run, close the files, gather the state."""
        # where an interrupted or given-up run stopped, it can go on from; a distorted mesh
        # cannot (it is never checkpointed: a resume starts from the last checkpoint before)
        stopped_early = finished and not self.stepping.done and self.status != "distorted"
        if (stopped_early and self.case.output.checkpoint_every and self.run_state is not None
                and self.checkpoint_at != self.step):  # fmt: skip
            self.save_state()
        self.fields.close()
        self.history.close()
        if finished and self.step > 0:
            self.snapshot = self.epoch.recorder.snapshot()
        self.epoch.destroy()

    def finish(self) -> RunResult:
        """summary.json, the final state and the plots; the result."""
        case, loaded, epoch, comm, log = self.case, self.loaded, self.epoch, self.comm, self.log
        out_dir, rows, step = self.out_dir, self.history.rows, self.step
        if case.output.plots and step > 0:
            epoch.recorder.plot_state(out_dir / "plots" / "deformed_mesh.png")
        summary = self._summary()
        if self.snapshot is not None:  # rank 0
            self.snapshot.save(out_dir / "final_state.npz")
            if loaded.final is not None:
                summary.update(loaded.final(case, self.snapshot, rows, out_dir / "plots"))
        summary = comm.bcast(summary, root=0)
        write_summary(out_dir / "summary.json", summary, self.rank)
        if self.rank == 0 and case.output.plots and rows:
            _plot(case, rows, out_dir)
            if loaded.plots is not None:
                loaded.plots(case, rows, out_dir / "plots")
        log.info(
            f"{self.status}: {step} steps, {self.iterations} Newton iterations, "
            f"{self.stepping.total_cuts} cut-backs, {self.remeshes} remeshes, "
            f"{summary['wall_time']:.2f} s; results in {out_dir}"
        )
        if loaded.headline is not None and rows and self.exit_code == EXIT_OK:
            log.info(loaded.headline(case, summary, out_dir))
        return RunResult(self.exit_code, summary, rows)

    def _summary(self) -> dict:
        """The run's statistics, its warnings and the case's outputs and reference."""
        case, loaded, epoch, rows, step = (self.case, self.loaded, self.epoch, self.history.rows,
                                           self.step)  # fmt: skip
        scene = epoch.scene
        wall = time.perf_counter() - self.wall0
        imbalances = self.imbalances
        summary = {
            "case": case.name,
            "status": self.status,
            "exit_code": self.exit_code,
            "message": self.message,
            "analysis": case.analysis,
            "formulation": case.formulation,
            "material": case.material.model,
            "final_load_factor": self.stepping.t,
            "steps": step,
            "newton_iterations": self.iterations,
            "newton_iterations_per_step": self.iterations / step if step else None,
            "cutbacks": self.stepping.total_cuts,
            "remeshes": self.remeshes,
            "remesh_time": self.remesh_time,
            "remesh_imbalance_max": max(imbalances, default=0.0),
            "remesh_imbalance_mean": float(np.mean(imbalances)) if imbalances else 0.0,
            "wall_time": wall,
            "setup_time": self.setup_time,
            "solve_time": self.solve_time,
            "kernel_evaluations": epoch.bridge.evaluations,
            # seconds per phase, the largest over the ranks (timing.breakdown)
            "timings": _max_over_ranks(self.comm, timing.breakdown(wall)),
            "dofs": scene.num_dofs(),
            "cells": scene.num_global_cells(),
            "nodes": scene.num_nodes(),
            "initial_nodes": self.initial_nodes,
            "initial_cells": self.initial_cells,
            "ranks": self.comm.size,
            "dolfinx": dolfinx.__version__,
        }
        if self.checkpoint is not None:
            summary["resumed_from_step"] = self.checkpoint.run.step
        if self.step_size_warnings:
            summary["warnings"] = [
                f"{len(self.step_size_warnings)} step(s) above loading.max_plastic_increment = "
                f"{case.loading.max_plastic_increment:g} (first: {self.step_size_warnings[0]}): "
                "the result depends on the step size; use more loading steps"
            ]  # fmt: skip
            self.log.info(f"warning: {summary['warnings'][0]}")
        if rows:
            summary["final"] = {k: v for k, v in rows[-1].items() if isinstance(v, float)}
            summary["pressure_oscillation"] = epoch.recorder.pressure_oscillation()
        if loaded.results is not None and rows:
            summary.update(self._hook("results", loaded.results, case, rows) or {})
        if loaded.reference is not None and self.exit_code == EXIT_OK:
            ref = self._hook("reference", loaded.reference, case, rows)
            if ref is not None:
                summary["reference"] = ref
                self.log.info(
                    f"{ref.get('quantity', 'result')}: computed {ref['computed']:.10g}, "
                    f"reference {ref['reference']:.10g}, relative error "
                    f"{ref['relative_error']:.3e}"
                )  # fmt: skip
        return summary

    def _hook(self, name: str, hook, *args):
        """A case script's hook on the history, or None (with a log line).

        None when the hook needs a column this run does not write (a pore pressure after a
        swap to a total-stress form).
        """
        rows = args[-1]
        try:
            return hook(*args)
        except KeyError as err:
            if not rows or not err.args or err.args[0] in rows[0]:
                raise  # not a missing history column: a bug of the hook
            self.log.info(f"  the case's {name}() needs the history column {err}, which this "
                          f"run (formulation {self.case.formulation}) does not write: "
                          "not computed")  # fmt: skip
            return None


def _residual_text(report) -> str:
    """The step line's residual: |R|/S of the blocks above round-off, or that all are at it."""
    if report.blocks is not None and report.blocks.at_round_off:
        return "|R| at round-off"
    return f"|R|/S = {report.relative_residual:.1e}"


def _check_step_size(case, comm, bridge, step: int, t: float, warnings: list[str]) -> None:
    """Record (and log the first) step whose plastic increment exceeds the case's bound."""
    increment = comm.allreduce(bridge.plastic_increment(), op=MPI.MAX)
    bound = case.loading.max_plastic_increment
    if increment > bound:
        if not warnings:
            get_logger().info(f"  warning: step {step} (t = {t:.4g}): plastic strain increment "
                              f"{increment:.3g} at 1 % of the points > "
                              f"loading.max_plastic_increment = {bound:g}")  # fmt: skip
        warnings.append(f"step {step}, t = {t:.4g}, increment {increment:.3g}")


def _history_until(path: Path, step: int) -> list[dict]:
    """The rows of an earlier run's history.csv up to ``step`` (a resume)."""
    rows = _read_history_file(Path(path)) if Path(path).is_file() else []
    return [row for row in rows if row["step"] <= step]


def _read_history_file(path: Path) -> list[dict]:
    """A run's history.csv rows; a spoiled one is a one-line CaseError (no step number)."""
    from gpfem_fenicsx.case import CaseError
    from gpfem_fenicsx.output.writers import read_history

    rows = _read_results(path, read_history)
    if any(not isinstance(row.get("step"), int) for row in rows):
        raise CaseError("DIR", f"{path} has a row without a step number")
    return rows


def _max_over_ranks(comm, parts: dict[str, float]) -> dict[str, float]:
    return {name: comm.allreduce(value, op=MPI.MAX) for name, value in parts.items()}


class _StopRequest:
    """SIGTERM / SIGINT during the step loop set a flag instead of killing the run.

    The loop looks at it before each step, so the run ends at the last converged step with
    its summary, final state and plots written (status ``interrupted``, exit code 130): what
    a batch system's time limit or a Ctrl-C leaves.  All ranks stop at the same step.
    """

    def __init__(self):
        import signal

        self.signal = 0
        self._previous = {}
        try:
            for number in (signal.SIGTERM, signal.SIGINT):
                self._previous[number] = signal.signal(number, self._handle)
        except ValueError:  # not the main thread: keep the default behaviour
            self._previous = {}

    def _handle(self, number, _frame) -> None:
        self.signal = int(number)

    def agreed(self, comm) -> bool:
        """Whether any rank has been signalled (collective)."""
        return comm.allreduce(self.signal, op=MPI.MAX) > 0

    def restore(self) -> None:
        import signal

        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous = {}


def _read_results(path: Path, reader):
    """``reader(path)``, with any failure to read a results file as a one-line CaseError."""
    from gpfem_fenicsx.case import CaseError

    try:
        return reader(path)
    except CaseError:
        raise
    except Exception as err:  # a truncated or hand-edited file: whatever it breaks
        raise CaseError("DIR", f"{path} cannot be read ({type(err).__name__}: {err})") from None


def _call_hook(folder: Path, name: str, hook, *args):
    """A case script's hook on a run's files, its failure as a one-line CaseError."""
    from gpfem_fenicsx.case import CaseError

    try:
        return hook(*args)
    except CaseError:
        raise
    except Exception as err:
        what = f"{type(err).__name__}: {err}"
        raise CaseError("DIR", f"{folder}: the case's {name}() failed on these files ({what}); "
                        "truncated or hand-edited?") from None  # fmt: skip


def replot(folder: Path, script: str | None = None) -> dict:
    """Redo a finished run's summaries and figures from what it wrote (no solve).

    Reads ``case.toml`` (with the hooks of ``script``, or of the project's case script its
    header names and hashes),
    ``history.csv`` and ``final_state.npz``; calls the script's ``results``, ``reference``,
    ``final`` and ``plots`` hooks and the generic history plots again; updates
    ``summary.json``.  For a changed post-processing on a long run.  A run killed outright
    (no summary of its last step) is rebuilt from its checkpoint, up to the checkpoint's step.

    Raises:
        CaseError: a file is missing or the history is empty.
    """
    import json

    from gpfem_fenicsx.case import CaseError, load_case
    from gpfem_fenicsx.output.snapshot import StateSnapshot

    folder = Path(folder)
    for name in ("case.toml", "history.csv"):
        if not (folder / name).is_file():
            raise CaseError("DIR", f"{folder / name} does not exist (not a run's output folder?)")
    loaded = load_case(str(folder / "case.toml"), script=script)
    case = loaded.case
    rows = _read_history_file(folder / "history.csv")
    if not rows:
        raise CaseError("DIR", f"{folder / 'history.csv'} has no converged step")
    summary_file = folder / "summary.json"
    summary = None
    if summary_file.is_file():
        summary = _read_results(summary_file, lambda p: json.loads(p.read_text()))
        if not isinstance(summary, dict):
            raise CaseError("DIR", f"{summary_file} does not hold a JSON object")
    if summary is None or not isinstance(summary.get("steps", 0), int) or (
            summary.get("steps", 0) < rows[-1]["step"]):  # fmt: skip
        # killed outright (no summary, or one of an earlier stop): from its checkpoint
        from gpfem_fenicsx.output.checkpoint import CheckpointError

        try:
            summary, rows = _summary_from_checkpoint(loaded, folder, rows)
        except CheckpointError as err:
            raise CaseError(
                "DIR",
                f"{summary_file} does not describe history.csv (the run "
                f"was killed?) and the checkpoint cannot stand in: {err}",
            ) from None
    if loaded.results is not None:
        summary.update(_call_hook(folder, "results", loaded.results, case, rows))
    if loaded.reference is not None and summary.get("exit_code") == EXIT_OK:
        summary["reference"] = _call_hook(folder, "reference", loaded.reference, case, rows)
    (folder / "plots").mkdir(exist_ok=True)
    state = folder / "final_state.npz"
    if loaded.final is not None and state.is_file():
        axisymmetric = case.analysis == "axisymmetric"
        snapshot = _read_results(state, lambda p: StateSnapshot.load(p, axisymmetric))
        summary.update(_call_hook(folder, "final", loaded.final, case, snapshot, rows,
                                  folder / "plots"))  # fmt: skip
    write_summary(folder / "summary.json", summary, 0)
    if case.output.plots:
        _call_hook(folder, "plot", _plot, case, rows, folder)
        if loaded.plots is not None:
            _call_hook(folder, "plots", loaded.plots, case, rows, folder / "plots")
    return summary


def _summary_from_checkpoint(loaded, folder: Path, rows: list[dict]) -> tuple[dict, list]:
    """(summary, rows up to the checkpoint) of a killed run; writes final_state.npz.

    The state of the checkpoint's step is rebuilt as a resumed run would start (serially),
    its stresses evaluated at zero increment, and gathered as the final state; the rows
    after the checkpoint are left out so that the summary, the profiles and the contours
    describe one step.
    """
    from gpfem_fenicsx.epoch import resume_epoch
    from gpfem_fenicsx.output.checkpoint import load_checkpoint

    case = loaded.case
    checkpoint = load_checkpoint(folder / CHECKPOINT, MPI.COMM_SELF)
    step = checkpoint.run.step
    epoch, _ = resume_epoch(case, bind(case.material), checkpoint, None, MPI.COMM_SELF)
    epoch.bridge.update()
    snapshot = epoch.recorder.snapshot()
    epoch.destroy()
    snapshot.save(folder / "final_state.npz")
    rows = [row for row in rows if row["step"] <= step]
    summary = {
        "case": case.name,
        "status": "killed",
        "exit_code": None,
        "message": f"no summary of the last step: rebuilt from the checkpoint of step {step}",
        "analysis": case.analysis,
        "formulation": case.formulation,
        "material": case.material.model,
        "final_load_factor": checkpoint.run.load_factor,
        "steps": step,
        "cutbacks": checkpoint.run.stepping.total_cuts,
        "remeshes": checkpoint.run.remeshes,
        "wall_time": checkpoint.run.wall_time,
        "cells": int(checkpoint.cloud.num_cells),
        "nodes": int(checkpoint.cloud.num_points),
        "initial_nodes": checkpoint.run.initial_nodes,
        "initial_cells": checkpoint.run.initial_cells,
        "final": {k: v for k, v in rows[-1].items() if isinstance(v, float)},
        "replotted_from_checkpoint_step": step,
    }
    return summary, rows


def _plot(case, rows, out_dir: Path) -> None:
    """The plots every run gets.

    Each rigid body's force against its travel, the boundary reactions, the Newton
    iterations per step (a case script's ``plots`` adds its own).
    """
    plots, axisymmetric = out_dir / "plots", case.analysis == "axisymmetric"
    scale, unit = force_unit(axisymmetric)
    bodies = [b.name for b in case.contact.bodies]
    for body in bodies:
        write(body_force_figure(rows, body, axisymmetric, case.name), plots / f"force_{body}.png")
    columns = [k for k in rows[0] if k.startswith("reaction_")
               and not any(k.startswith(f"reaction_{b}_") for b in bodies)]  # fmt: skip
    if columns:  # against the imposed displacement, or the load factor where none moves
        moved = any(r.get("imposed_displacement", 0.0) != 0.0 for r in rows)
        x = "imposed_displacement" if moved else "load_factor"
        xlabel = "imposed displacement (m)" if moved else "load factor"
        plot_history(rows, x, columns, plots / "reactions.png", xlabel, f"reaction ({unit})",
                     case.name, scale)  # fmt: skip
    plot_history(rows, "step", ["newton_iterations"], plots / "newton_iterations.png",
                 "converged step", "Newton iterations", case.name)  # fmt: skip
