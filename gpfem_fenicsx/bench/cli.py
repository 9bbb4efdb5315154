"""``gpfem bench STUDY``: dispatch to the studies, print progress, say where results are."""

from __future__ import annotations

from pathlib import Path

from gpfem_fenicsx.case import CaseError


def run_bench(args) -> int:
    """Run one study from parsed CLI arguments; returns the exit code."""
    out = args.out if args.out is not None else Path("results") / "bench" / args.study
    if args.study == "accuracy":
        from .accuracy import run_accuracy

        run_accuracy(out, args.quick, args.problem)
    elif args.study == "stability":
        from .stability import run_stability

        run_stability(out, args.quick, args.problem)
    elif args.study == "scaling":
        from .scaling import run_scaling

        if any(n < 1 for n in args.ranks):
            raise CaseError("--ranks", f"must be positive, got {args.ranks}")
        run_scaling(out, args.quick, args.ranks, args.max_dofs)
    elif args.study == "footing":
        from .footing import run_footing

        run_footing(out, args.quick)
    elif args.study == "remesh":
        from .remesh import run_remesh

        run_remesh(out, args.quick)
    elif args.study == "references":
        return _references(out, args.update, args.problem)
    elif args.study == "cases":
        from .cases import run_cases

        print(f"wrote {run_cases(out, args.problem)}")
    else:
        from .docs import write_docs

        root = args.out if args.out is not None else Path("results") / "bench"
        path = write_docs(root, Path("docs"))
        print(f"wrote {path}")
        return 0
    print(f"results in {out}")
    return 0


def _references(out: Path, update: bool, only: list[str] | None) -> int:
    """Rerun the headline runs; print measured against stored; store them with ``update``."""
    import subprocess

    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.simulation import run_case

    from . import references as ref

    keys = only or list(ref.RUNS)
    unknown = sorted(set(keys) - set(ref.RUNS))
    if unknown:
        raise CaseError("--problem", f"unknown headline run {unknown[0]!r} "
                                     f"(known: {', '.join(ref.RUNS)})")  # fmt: skip
    if update and only:
        raise CaseError("--update", "stores every headline run: drop --problem")
    measured, failures = {}, []
    for key in keys:
        run = ref.RUNS[key]
        print(f"{key}: {run.case} {' '.join(run.overrides)}", flush=True)
        result = run_case(load_case(run.case, list(run.overrides)), out / key)
        measured[key] = ref.measure(key, result.summary, result.history)
        for name, value in measured[key].items():
            print(f"  {name} = {value:.6g}")
        if not update:
            failures += ref.deviations(key, measured[key])
    if update:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=ref.REFERENCE_FILE.parent.parent,
        ).stdout.strip()
        path = ref.write(measured, commit or "unknown")
        from gpfem_fenicsx import manual

        changed = manual.write()
        print(f"stored {path}; regenerated {', '.join(str(p) for p in changed) or 'nothing'}")
        return 0
    for line in failures:
        print(f"moved: {line}")
    print("all within tolerance" if not failures else f"{len(failures)} moved")
    return 1 if failures else 0
