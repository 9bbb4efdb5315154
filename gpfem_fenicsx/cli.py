"""Command line: ``gpfem run | validate | list | replot | material-test | bench``.

Parses, logs, reports.

Exit codes: 0 done, 2 invalid input (one line ``error: <key>: <reason>`` on stderr),
3 the solver gave up after its step cut-backs (results so far are kept), 130 stopped by
SIGTERM / SIGINT between steps (the outputs of the steps done are complete).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from gpfem_fenicsx.case import CaseError, list_cases, load_case


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    from gpfem_fenicsx import __version__

    p = _Parser(prog="gpfem", description="PFEM for geotechnical penetration problems (FEniCSx)")
    p.add_argument("--version", action="version", version=f"gpfem-fenicsx {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run a case")
    run.add_argument("case", help="case script path, case.toml, or name from `gpfem list`")
    run.add_argument(
        "--out", type=Path, default=None, help="output directory (default results/<name>)"
    )
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a case key, e.g. material.E=2e4 (repeatable)")  # fmt: skip
    run.add_argument("--force", action="store_true",
                     help="replace an earlier run's results in the output folder")  # fmt: skip
    run.add_argument("-v", "--verbose", action="store_true")
    val = sub.add_parser("validate", help="check a case without solving")
    val.add_argument("case")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    sub.add_parser("list", help="list the case scripts")
    rs = sub.add_parser("resume", help="go on with a run from its checkpoint")
    rs.add_argument("folder", type=Path, help="the run's output folder (holds checkpoint.h5)")
    rs.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a solver., loading., output. or remeshing. setting from here",
    )
    rs.add_argument("-v", "--verbose", action="store_true")
    rp = sub.add_parser("replot", help="redo a finished run's summary and plots (no solve)")
    rp.add_argument("folder", type=Path, help="the run's output folder (holds case.toml)")
    rp.add_argument("--case", default=None, metavar="SCRIPT",
                    help="the case script whose outputs and plots to redo (default: the "
                         "project's script that wrote case.toml)")  # fmt: skip
    mt = sub.add_parser("material-test", help="drive one material point along a lab path")
    mt.add_argument("case", nargs="?", default=None,
                    help="take the material from this case (else --model, defaults)")  # fmt: skip
    mt.add_argument("--model", default=None, help="material model (hencky, tresca, cam_clay, ...)")
    mt.add_argument("--path", required=True,
                    help="isotropic | oedometer | undrained_triaxial | drained_triaxial | "
                         "simple_shear")  # fmt: skip
    mt.add_argument("--to", dest="targets", required=True, metavar="X[,X...]",
                    help="successive targets of the control strain (eps_v, eps_a or gamma), "
                         "e.g. 0.2 or 0.1,0.05 (load, then unload)")  # fmt: skip
    mt.add_argument("--steps", type=int, default=100, help="steps per segment (default 100)")
    mt.add_argument("--out", type=Path, default=None,
                    help="output directory (default results/material_test/MODEL_PATH)")  # fmt: skip
    mt.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a material key, e.g. material.OCR=2 (repeatable)")  # fmt: skip
    sub.add_parser("compile", help="compile the material kernels and the default forms into "
                   "the caches (make install runs it)")  # fmt: skip
    docs = sub.add_parser("docs", help="regenerate docs/keys.md and the README's tables")
    docs.add_argument("--check", action="store_true",
                      help="only say which are stale (exit 1 if any)")  # fmt: skip
    bench = sub.add_parser("bench", help="accuracy, stability and scaling studies")
    bench.add_argument("study",
                       choices=("accuracy", "stability", "scaling", "footing", "remesh",
                                "docs", "references", "cases"),
                       help="accuracy: error against wall time and dofs; stability: extreme "
                            "cases; scaling: time per step and its split, 1 and 2 ranks; "
                            "footing: Nc of the deep footing against mesh size; remesh: "
                            "the cavity's error against the number of remeshes; "
                            "docs: write docs/benchmarks.md from the results; references: "
                            "rerun the headline runs against references/headline.json; "
                            "cases: run every case at its defaults and store its run time "
                            "(references/cases.json, the README's table)")  # fmt: skip
    bench.add_argument("--update", action="store_true",
                       help="references: store the measured values (an intended change) and "
                            "regenerate the README's table from them")  # fmt: skip
    bench.add_argument("--quick", action="store_true",
                       help="the short version (coarse levels, fewer formulations)")  # fmt: skip
    bench.add_argument("--out", type=Path, default=None,
                       help="output directory (default results/bench/STUDY)")  # fmt: skip
    bench.add_argument("--problem", action="append", default=None, metavar="NAME",
                       help="only this problem (repeatable)")  # fmt: skip
    bench.add_argument("--ranks", type=int, nargs="+", default=[1, 2],
                       help="scaling: MPI ranks to run (default 1 2)")  # fmt: skip
    bench.add_argument("--max-dofs", type=float, default=None,
                       help="scaling: the largest size in dofs (default 1e6)")  # fmt: skip
    return p


def _rank() -> int:
    if "mpi4py" in sys.modules or "gpfem_fenicsx.compat" in sys.modules:
        from gpfem_fenicsx.compat import MPI

        return MPI.COMM_WORLD.rank
    return 0


def _error(message: str, code: int = 2) -> int:
    if _rank() == 0:
        sys.stderr.write(f"error: {message}\n")
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gpfem`` console script."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for name, path in list_cases().items():
                print(f"{name:40s} {_describe(path)}")
            return 0
        if args.command == "material-test":
            return _material_test(args)
        if args.command == "replot":
            from gpfem_fenicsx.simulation import replot

            summary = replot(args.folder, script=args.case)
            print(f"{summary.get('case', args.folder)}: summary and plots redone in {args.folder}")
            return 0
        if args.command == "resume":
            return _resume(args)
        if args.command == "docs":
            return _docs(args.check)
        if args.command == "compile":
            from gpfem_fenicsx.warmup import compile_all

            print(f"compiled in {compile_all():.0f} s; later runs read the caches")
            return 0
        if args.command == "bench":
            from gpfem_fenicsx.bench.cli import run_bench

            return run_bench(args)
        loaded = load_case(args.case, args.overrides)
        if args.command == "validate":
            print(f"{loaded.case.name}: valid ({loaded.source})")
            return 0
        from gpfem_fenicsx.output.log import setup_logging
        from gpfem_fenicsx.simulation import run_case

        out = args.out if args.out is not None else Path("results") / loaded.case.name
        _prepare_folder(out, args.force)
        setup_logging(args.verbose)
        return run_case(loaded, out).exit_code
    except CaseError as err:
        return _error(str(err))
    except KeyboardInterrupt:
        return _error("interrupted", 130)


def _docs(check: bool) -> int:
    from gpfem_fenicsx import manual

    if check:
        stale = manual.stale()
        for path in stale:
            print(f"stale: {path} (gpfem docs rewrites it)")
        return 1 if stale else 0
    for path in manual.write():
        print(f"wrote {path}")
    return 0


def _prepare_folder(out: Path, force: bool) -> None:
    """The run folder checked (every rank) and an earlier run removed (rank 0) first."""
    from gpfem_fenicsx.compat import MPI

    from gpfem_fenicsx.output.folder import check_writable_folder, prepare_run_folder

    comm = MPI.COMM_WORLD
    error = None
    if comm.rank == 0:
        try:
            prepare_run_folder(out, force)
        except CaseError as err:
            error = (err.key, err.reason)
    error = comm.bcast(error, root=0)
    if error is not None:
        raise CaseError(*error)
    check_writable_folder(out)  # the other ranks see it too


#: the settings a resumed run may change (the mesh, material and bodies come with the state)
RESUMABLE = ("solver.", "loading.", "output.", "remeshing.")


def _resume(args) -> int:
    """``gpfem resume DIR``: the run in DIR goes on from DIR/checkpoint.h5."""
    from gpfem_fenicsx.output.checkpoint import CheckpointError
    from gpfem_fenicsx.output.log import setup_logging
    from gpfem_fenicsx.simulation import run_case

    for text in args.overrides:
        key = text.split("=", 1)[0].strip()
        if not key.startswith(RESUMABLE):
            raise CaseError(key, "cannot change on resume (only "
                            + ", ".join(f"{p}*" for p in RESUMABLE) + ")")  # fmt: skip
    case_file = args.folder / "case.toml"
    if not case_file.is_file():
        raise CaseError("DIR", f"{case_file} does not exist (not a run's output folder?)")
    loaded = load_case(str(case_file), args.overrides)
    from gpfem_fenicsx.output.fields import FieldWriter, read_series
    from gpfem_fenicsx.simulation import _history_until

    # a spoiled history or field series: refused before any work
    _history_until(args.folder / "history.csv", 0)
    read_series(args.folder / "fields" / FieldWriter.INDEX)
    setup_logging(args.verbose)
    try:
        return run_case(loaded, args.folder, resume=True).exit_code
    except CheckpointError as err:
        raise CaseError("DIR", str(err)) from None


def _material_test(args) -> int:
    """``gpfem material-test``: CSV + PNG of one material point along a path."""
    from gpfem_fenicsx.case.convert import material_from_overrides
    from gpfem_fenicsx.material_test import CONTROL, PATHS, MaterialTestError, run_material_test
    from gpfem_fenicsx.output.plots import plot_material_test
    from gpfem_fenicsx.output.writers import write_columns

    if args.path not in PATHS:
        raise CaseError("--path", f"must be one of {', '.join(PATHS)}; got {args.path!r}")
    try:
        targets = [float(v) for v in args.targets.split(",") if v.strip()]
    except ValueError:
        raise CaseError("--to", f"expected comma-separated numbers, got {args.targets!r}") from None
    if not targets:
        raise CaseError("--to", "give at least one target")
    if not all(math.isfinite(v) for v in targets):
        raise CaseError("--to", f"the targets must be finite numbers, got {args.targets!r}")
    if args.steps < 1:
        raise CaseError("--steps", f"must be >= 1, got {args.steps}")
    if args.case is not None:
        if args.model is not None:
            raise CaseError("--model", "give a case or --model, not both")
        spec = load_case(args.case, args.overrides).case.material
    else:
        if args.model is None:
            raise CaseError("--model", "give a case or --model")
        from gpfem_fenicsx.case.schema import MATERIALS

        if args.model not in MATERIALS:
            raise CaseError("--model", f"must be one of {', '.join(MATERIALS)}; got {args.model!r}")
        spec = material_from_overrides(args.model, args.overrides)
    out = args.out or Path("results") / "material_test" / f"{spec.model}_{args.path}"
    code, message = 0, ""
    try:
        columns = run_material_test(spec, args.path, targets, args.steps)
    except MaterialTestError as err:
        columns, code, message = err.partial, 3, str(err)
    if columns:
        write_columns(out / "material_test.csv", columns)
        plot_material_test(columns, CONTROL[args.path], out / "material_test.png",
                           title=f"{spec.model}: {args.path.replace('_', ' ')}",
                           critical_slope=getattr(spec, "M", None))  # fmt: skip
        last = {k: float(v[-1]) for k, v in columns.items()}
        if not code and not all(math.isfinite(v) for v in last.values()):
            code, message = 3, "the state is not finite at the end of the path"
        print(f"{spec.model} {args.path}: {len(columns['p']) - 1} steps; final p' = "
              f"{last['p']:.6g} Pa (J p' = {last['p_kirchhoff']:.6g} Pa), q = {last['q']:.6g} "
              f"Pa, eps_v = {last['eps_v']:.4g}, eps_q = {last['eps_q']:.4g}; results in {out}")
        if spec.model == "cam_clay" and args.path in ("isotropic", "oedometer") and not code:
            from gpfem_fenicsx.material_test import compression_slopes

            laws, cauchy = compression_slopes(columns, args.steps)
            print(f"last segment: d eps_v / d ln(J p') = {laws:.5g} (the measure of kappa* and "
                  f"lambda*), d eps_v / d ln p' = {cauchy:.5g} (Cauchy p')")  # fmt: skip
    if code:
        return _error(f"material test stopped: {message}", code)
    return 0


def _describe(path: Path) -> str:
    try:
        return load_case(str(path)).case.description
    except CaseError as err:
        return f"(invalid: {err})"


if __name__ == "__main__":
    sys.exit(main())
