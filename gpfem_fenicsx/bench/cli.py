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
    else:
        from .docs import write_docs

        root = args.out if args.out is not None else Path("results") / "bench"
        path = write_docs(root, Path("docs"))
        print(f"wrote {path}")
        return 0
    print(f"results in {out}")
    return 0
