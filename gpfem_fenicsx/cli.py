"""Command line: ``gpfem run | validate | list``.  Parses, logs, reports; no physics here.

Exit codes: 0 done, 2 invalid input (one line ``error: <key>: <reason>`` on stderr),
3 the solver gave up after its step cut-backs (results so far are kept).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gpfem_fenicsx.case import CaseError, list_cases, load_case


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gpfem", description="PFEM for geotechnical penetration problems (FEniCSx)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run a case")
    run.add_argument("case", help="case script path, case.toml, or name from `gpfem list`")
    run.add_argument(
        "--out", type=Path, default=None, help="output directory (default results/<name>)"
    )
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a case key, e.g. material.E=2e4 (repeatable)")  # fmt: skip
    run.add_argument("-v", "--verbose", action="store_true")
    val = sub.add_parser("validate", help="check a case without solving")
    val.add_argument("case")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    sub.add_parser("list", help="list the case scripts")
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
        loaded = load_case(args.case, args.overrides)
        if args.command == "validate":
            print(f"{loaded.case.name}: valid ({loaded.source})")
            return 0
        from gpfem_fenicsx.output.log import setup_logging
        from gpfem_fenicsx.simulation import run_case

        setup_logging(args.verbose)
        out = args.out if args.out is not None else Path("results") / loaded.case.name
        return run_case(loaded, out).exit_code
    except CaseError as err:
        return _error(str(err))
    except KeyboardInterrupt:
        return _error("interrupted", 130)


def _describe(path: Path) -> str:
    try:
        return load_case(str(path)).case.description
    except CaseError as err:
        return f"(invalid: {err})"


if __name__ == "__main__":
    sys.exit(main())
