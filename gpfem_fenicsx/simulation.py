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
from gpfem_fenicsx.constitutive import ConstitutiveBridge
from gpfem_fenicsx.diagnostics import minimum_angle, minimum_shape_quality
from gpfem_fenicsx.formulations import get_formulation
from gpfem_fenicsx.geometry import build_mesh
from gpfem_fenicsx.materials import bind
from gpfem_fenicsx.output.fields import FieldWriter
from gpfem_fenicsx.output.log import Progress, format_duration, get_logger
from gpfem_fenicsx.output.plots import plot_history
from gpfem_fenicsx.output.writers import HistoryWriter, read_run_id, write_case, write_summary
from gpfem_fenicsx.run_state import ManagerCounters, RunState, StepperState
from gpfem_fenicsx.scene import Scene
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


def _remesh_settings(case, initial_nodes: int):
    """The particle manager's settings; ``max_nodes`` 0 means 4x the initial particles."""
    from gpfem_fenicsx.particles import AdaptSettings, RemeshSettings

    r = case.remeshing
    return RemeshSettings(
        every=r.every,
        min_angle=r.min_angle,
        min_quality=r.min_quality,
        mapping=r.mapping,
        local=r.local,
        quality_angle=r.quality_angle,
        nominal_step=1.0 / case.loading.total_steps,
        adapt=AdaptSettings(
            min_size=r.min_size,
            refine_threshold=r.refine_threshold,
            remove_fraction=r.remove_fraction,
            boundary_clearance=r.boundary_clearance,
            boundary_angle=r.boundary_angle,
            max_nodes=r.max_nodes or 4 * initial_nodes,
            refine_contact=r.refine_contact,
            contact_size=r.contact_size,
            sliver_angle=r.sliver_angle,
            wrap_tolerance=r.wrap_tolerance,
        ),
    )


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

    ``resume``: go on from ``out_dir/checkpoint`` (``output.checkpoint_every``): the mesh,
    particle and Gauss-point state, load factor and counters of the step it was written at;
    history.csv and the field series keep what was written up to that step.

    Raises:
        CheckpointError: ``resume`` without a readable checkpoint (nothing is written).
    """
    from gpfem_fenicsx.epoch import Epoch, initial_node_sizes, remesh_epoch, resume_epoch
    from gpfem_fenicsx.output.checkpoint import CheckpointError, load_checkpoint

    log = get_logger()
    case = loaded.case
    rank = comm.rank
    wall0 = time.perf_counter()
    timing.reset()
    timing.begin("setup")
    out_dir = Path(out_dir)
    checkpoint = load_checkpoint(out_dir / "checkpoint", comm) if resume else None
    run = checkpoint.run if checkpoint else None
    if run is not None:
        run_id = run.run_id
        if run_id != read_run_id(out_dir / "case.toml"):
            here = out_dir / "case.toml"
            raise CheckpointError(f"{out_dir / 'checkpoint'} belongs to another run than the "
                                  f"one in {here} (the run ids differ)")  # fmt: skip
    else:
        run_id = comm.bcast(uuid.uuid4().hex if rank == 0 else None, root=0)
    if rank == 0:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "plots").mkdir(exist_ok=True)
    comm.barrier()
    write_case(out_dir / "case.toml", case, loaded.script or loaded.source, rank, run_id)

    material = bind(case.material)
    if checkpoint is None:
        fields = FieldWriter(out_dir / "fields", comm)
        tagged = build_mesh(case.geometry, case.mesh, comm)
        epoch = Epoch(case, material, tagged, fields)
        epoch.start_from_initial_state()
        boundary_ids = dict(tagged.boundary_ids)
    else:
        fields = FieldWriter(out_dir / "fields", comm, resume_until=run.time,
                             name=f"solution_r{run.step}")  # fmt: skip
        epoch, total = resume_epoch(case, material, checkpoint, fields, comm)
        boundary_ids = dict(run.boundary_ids)
    manager = None
    if case.remeshing.enabled:  # no particle manager (and no gmsh after set-up) otherwise
        from gpfem_fenicsx.particles import ParticleManager, RemeshError

        initial_nodes = run.initial_counts.get("initial_nodes") if run else None
        manager = ParticleManager(_remesh_settings(case, initial_nodes or epoch.scene.num_nodes()))
        if run is None:
            initial_node_sizes(epoch)
        elif run.particle_manager is not None:
            run.particle_manager.apply(manager)
    history = HistoryWriter(out_dir / "history.csv", rank)
    if run is not None:
        history.resume(_history_until(out_dir / "history.csv", run.step))
    timing.end()
    setup_time = time.perf_counter() - wall0
    scene = epoch.scene
    initial_counts = run.initial_counts if run else {
        "initial_nodes": scene.num_nodes(), "initial_cells": scene.num_global_cells()}  # fmt: skip
    log.info(
        f"{case.name}: {case.analysis}, formulation {case.formulation}, "
        f"material {case.material.model}; "
        f"{scene.num_global_cells()} cells, {scene.num_nodes()} nodes, {scene.num_dofs()} dofs, "
        f"{comm.size} rank(s); set-up {setup_time:.2f} s"
        + (f"; remeshing ({case.remeshing.mapping} mapping)" if manager else "")
        + (f"; resumed at step {run.step}, t = {run.time:.6g}" if run else "")
    )

    columns = _DerivedColumns(case)
    stepping = StepController(case.loading.total_steps, case.loading.max_cuts, case.loading.growth)
    every = case.output.fields_every
    checkpoint_every = case.output.checkpoint_every
    step, iterations, solve_time, status, exit_code = 0, 0, 0.0, "completed", EXIT_OK
    cuts_before, remeshes, remesh_time, imbalances = 0, 0, 0.0, []
    written_at = 0
    if checkpoint is None:
        total = np.zeros_like(scene.field_values("displacement"))
        epoch.recorder.write_fields(0.0, total)
    else:
        stepping.restore(dataclasses.asdict(run.stepping))
        step, iterations, solve_time = run.step, run.newton_iterations, run.solve_time
        remeshes, remesh_time, imbalances = run.remeshes, run.remesh_time, list(run.imbalances)
        written_at = step  # the fields of the checkpoint's step are in the series
        wall0 -= run.wall_time
        setup_time = run.setup_time
    message = ""
    step_size_warnings: list[str] = []
    finished = False  # the loop ended normally (or gave up): the final state is gathered
    snapshot = None
    checkpoint_at = step if checkpoint is not None else -1
    run_state = None  # the driver's state at the last converged step (for a checkpoint)

    def save_state() -> None:
        """Checkpoint of the last converged step (collective)."""
        from gpfem_fenicsx.epoch import checkpoint_cloud
        from gpfem_fenicsx.output.checkpoint import save_checkpoint

        with timing.timed("output"):
            x = epoch.scene.solution.x.array
            kept = x.copy()
            x[:] = epoch.predictor.converged  # a failed solve leaves its last iterate in x
            try:
                cloud = checkpoint_cloud(epoch, total)
            finally:
                x[:] = kept
            nodes = cloud.num_points if cloud is not None else None
            state = dataclasses.replace(run_state, wall_time=time.perf_counter() - wall0,
                                        nodes_in_cloud=nodes)  # fmt: skip
            save_checkpoint(out_dir / "checkpoint", cloud, state, rank)

    def converged_state() -> RunState:
        contact = epoch.contact
        relaxation = epoch.relaxation
        return RunState(
            run_id=run_id, step=step, time=stepping.t,
            stepping=StepperState(**stepping.state()),
            newton_iterations=iterations, solve_time=solve_time, remeshes=remeshes,
            remesh_time=remesh_time, imbalances=tuple(float(v) for v in imbalances),
            predictor_dt=epoch.predictor.dt,
            relaxation=None if relaxation is None else tuple(float(v) for v in relaxation),
            body_offsets=(tuple(tuple(float(c) for c in o) for o in contact.previous_offsets)
                          if contact is not None else ()),
            particle_manager=ManagerCounters.of(manager) if manager is not None else None,
            boundary_ids=dict(boundary_ids), initial_counts=dict(initial_counts),
            setup_time=setup_time,
        )  # fmt: skip

    stop = _StopRequest()
    progress = Progress(stepping.t, time.perf_counter())
    try:
        while not stepping.done:
            if stop.agreed(comm):  # a batch system's SIGTERM, or Ctrl-C: end cleanly
                status, exit_code = "interrupted", EXIT_INTERRUPTED
                message = f"stopped by signal {stop.signal} at t = {stepping.t:.6g}"
                log.info(f"{message}; results up to it are kept in {out_dir}")
                if written_at != step or step == 0:
                    epoch.recorder.write_fields(stepping.t, total)
                break
            scene, bridge, solver = epoch.scene, epoch.bridge, epoch.solver
            contact, predictor, recorder = epoch.contact, epoch.predictor, epoch.recorder
            dt = stepping.next_increment()
            t_old, t_new = stepping.t, stepping.t + dt
            epoch.set_load_step(t_old, t_new)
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
            solve_time += elapsed
            iterations += report.iterations
            if not report.converged:
                log.info(
                    f"  step {step + 1}: t = {t_new:.5g} not converged ({report.reason_name} after "
                    f"{report.iterations} iterations{_failure_reason(epoch)}); "
                    f"cutting the step to {dt / 2:.3g}"
                )
                cuts_before += 1
                stepping.reject()
                continue
            reactions = recorder.reactions(solver)
            if case.loading.max_plastic_increment > 0.0:
                _check_step_size(case, comm, bridge, step + 1, t_new, step_size_warnings)
            bridge.commit()
            scene.commit_fields()
            if contact is not None:
                contact.commit()
            increment = scene.field_values("displacement")
            scene.move_mesh(increment)
            total += increment
            predictor.accept(dt)
            stepping.accept(dt)
            step += 1
            angle = minimum_angle(scene.mesh)
            remeshed = 0
            reason = None
            if manager is not None and not stepping.done:
                quality = minimum_shape_quality(scene.mesh) if case.remeshing.min_quality else 1.0
                reason = manager.due(step, angle, quality)
            if reason is not None:
                tic_r = time.perf_counter()
                try:
                    new_epoch, new_total, info = remesh_epoch(epoch, manager, total, fields,
                                                              reason, step, stepping.t)  # fmt: skip
                except RemeshError as err:
                    log.info(f"  remesh after step {step} failed ({err}); keeping the mesh")
                    manager.last_step = step
                else:
                    imbalance = new_epoch.start_relaxation(
                        stepping.t, case.remeshing.relaxation_steps / case.loading.total_steps
                    )
                    imbalances.append(imbalance)
                    epoch.destroy()
                    epoch, total = new_epoch, new_total
                    remeshed, remeshes = 1, remeshes + 1
                    corrected = info.corrections[0]
                    where = new_epoch.imbalance_location()
                    log.info(
                        f"  {info.line()}; imbalance {imbalance:.2e} E L, largest at "
                        f"({where[0]:.3g}, {where[1]:.3g})"
                        + (
                            f", {corrected} state(s) returned to the yield surface"
                            if corrected
                            else ""
                        )
                    )
                    angle = minimum_angle(epoch.scene.mesh)
                remesh_time += time.perf_counter() - tic_r
            scene = epoch.scene
            row = {
                "step": step,
                "time": stepping.t,
                **(
                    {"physical_time": case.loading.physical_time(stepping.t)}
                    if case.loading.schedule
                    else {}
                ),
                "imposed_displacement": scene.imposed_displacement(stepping.t),
                **reactions,
                **epoch.recorder.probes(total),
                "newton_iterations": report.iterations,
                "residual_evaluations": report.residual_evaluations,
                "cutbacks": cuts_before,
                "step_wall_time": elapsed,
                "nodes": scene.num_nodes(),
                "cells": scene.num_global_cells(),
                "remeshed": remeshed,
                "remesh_imbalance": imbalances[-1] if remeshed else 0.0,
                "min_angle": angle,
            }
            row.update(columns(row))
            cuts_before = 0
            with timing.timed("output"):
                history.write(row)
            if (every and step % every == 0) or stepping.done:
                epoch.recorder.write_fields(stepping.t, total)
                written_at = step
            run_state = converged_state()
            distorted = angle < case.output.stop_min_angle
            if checkpoint_every and step % checkpoint_every == 0 and not distorted:
                save_state()
                checkpoint_at = step
            left = progress.remaining(stepping.t, time.perf_counter())
            log.info(
                f"  step {step:4d}  t = {stepping.t:.4f}  dt = {dt:.3g}"
                f"  newton {report.iterations:2d}"
                f"  |R|/S = {report.relative_residual:.1e}  {elapsed:.2f} s"
                + (f"  (about {format_duration(left)} left)" if not stepping.done else "")
            )
            if distorted:
                status = "distorted"
                message = (f"smallest cell angle {angle:.2f} deg < "
                           f"{case.output.stop_min_angle} at t = {stepping.t:.5g}")  # fmt: skip
                log.info(f"mesh distorted: {message}; stopping"
                         + ("" if manager else " (no remeshing)"))  # fmt: skip
                if checkpoint_every and checkpoint_at > 0:
                    log.info(f"  the checkpoint of step {checkpoint_at} is kept: a distorted "
                             "mesh is no state to go on from")  # fmt: skip
                if written_at != step:
                    epoch.recorder.write_fields(stepping.t, total)
                    written_at = step
                break
        finished = True
    except GaveUp as err:
        finished = True
        status, exit_code, message = "gave_up", EXIT_GAVE_UP, str(err)
        log.info(f"solver gave up: {err}; results up to t = {stepping.t:.5g} are kept in {out_dir}")
        if written_at != step or step == 0:
            epoch.recorder.write_fields(stepping.t, total)
    finally:
        stop.restore()
        # where an interrupted or given-up run stopped, it can go on from; a distorted mesh
        # cannot (it is never checkpointed: a resume starts from the last checkpoint before)
        stopped_early = finished and not stepping.done and status != "distorted"
        if stopped_early and checkpoint_every and run_state is not None and checkpoint_at != step:
            save_state()
        fields.close()
        history.close()
        if finished and step > 0:
            snapshot = epoch.recorder.snapshot()
        epoch.destroy()
    if case.output.plots and step > 0:
        epoch.recorder.plot_state(out_dir / "plots" / "deformed_mesh.png")

    scene = epoch.scene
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
        "remeshes": remeshes,
        "remesh_time": remesh_time,
        "remesh_imbalance_max": max(imbalances, default=0.0),
        "remesh_imbalance_mean": float(np.mean(imbalances)) if imbalances else 0.0,
        "wall_time": wall,
        "setup_time": setup_time,
        "solve_time": solve_time,
        "kernel_evaluations": epoch.bridge.evaluations,
        # seconds per phase, the largest over the ranks (timing.breakdown)
        "timings": _max_over_ranks(comm, timing.breakdown(wall)),
        "dofs": scene.num_dofs(),
        "cells": scene.num_global_cells(),
        "nodes": scene.num_nodes(),
        **initial_counts,
        "ranks": comm.size,
        "dolfinx": dolfinx.__version__,
    }
    if checkpoint is not None:
        summary["resumed_from_step"] = checkpoint.run.step
    if step_size_warnings:
        summary["warnings"] = [
            f"{len(step_size_warnings)} step(s) above loading.max_plastic_increment = "
            f"{case.loading.max_plastic_increment:g} (first: {step_size_warnings[0]}): the "
            "result depends on the step size; use more loading steps"
        ]  # fmt: skip
        log.info(f"warning: {summary['warnings'][0]}")
    if history.rows:
        summary["final"] = {k: v for k, v in history.rows[-1].items() if isinstance(v, float)}
        summary["pressure_oscillation"] = epoch.recorder.pressure_oscillation()
    if loaded.results is not None and history.rows:
        summary.update(loaded.results(case, history.rows))
    if loaded.reference is not None and exit_code == EXIT_OK:
        summary["reference"] = loaded.reference(case, history.rows)
        ref = summary["reference"]
        log.info(
            f"{ref.get('quantity', 'result')}: computed {ref['computed']:.10g}, reference "
            f"{ref['reference']:.10g}, relative error {ref['relative_error']:.3e}"
        )
    if snapshot is not None:  # rank 0
        snapshot.save(out_dir / "final_state.npz")
        if loaded.final is not None:
            summary.update(loaded.final(case, snapshot, history.rows, out_dir / "plots"))
    summary = comm.bcast(summary, root=0)
    write_summary(out_dir / "summary.json", summary, rank)
    if rank == 0 and case.output.plots and history.rows:
        _plot(case, history.rows, out_dir)
        if loaded.plots is not None:
            loaded.plots(case, history.rows, out_dir / "plots")
    log.info(
        f"{status}: {step} steps, {iterations} Newton iterations, {stepping.total_cuts} cut-backs, "
        f"{remeshes} remeshes, {wall:.2f} s; results in {out_dir}"
    )
    return RunResult(exit_code, summary, history.rows)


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
    from gpfem_fenicsx.output.writers import read_history

    rows = _read_results(Path(path), read_history) if Path(path).is_file() else []
    if any(not isinstance(row.get("step"), int) for row in rows):
        from gpfem_fenicsx.case import CaseError

        raise CaseError("DIR", f"{path} has a row without a step number")
    return [row for row in rows if row["step"] <= step]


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
    from gpfem_fenicsx.output.writers import read_history

    folder = Path(folder)
    for name in ("case.toml", "history.csv"):
        if not (folder / name).is_file():
            raise CaseError("DIR", f"{folder / name} does not exist (not a run's output folder?)")
    loaded = load_case(str(folder / "case.toml"), script=script)
    case = loaded.case
    rows = _read_results(folder / "history.csv", read_history)
    if not rows:
        raise CaseError("DIR", f"{folder / 'history.csv'} has no converged step")
    if any(not isinstance(row.get("step"), int) for row in rows):
        raise CaseError("DIR", f"{folder / 'history.csv'} has a row without a step number")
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
    checkpoint = load_checkpoint(folder / "checkpoint", MPI.COMM_SELF)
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
        "final_time": checkpoint.run.time,
        "steps": step,
        "cutbacks": checkpoint.run.stepping.total_cuts,
        "remeshes": checkpoint.run.remeshes,
        "wall_time": checkpoint.run.wall_time,
        "cells": int(checkpoint.cloud.num_cells),
        "nodes": int(checkpoint.cloud.num_points),
        **checkpoint.run.initial_counts,
        "final": {k: v for k, v in rows[-1].items() if isinstance(v, float)},
        "replotted_from_checkpoint_step": step,
    }
    return summary, rows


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
