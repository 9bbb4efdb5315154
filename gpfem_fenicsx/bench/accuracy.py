"""``gpfem bench accuracy``: error against wall time and dofs for every closed-form problem.

Each study is one verification case with a closed form (or a 1-D reference, or a
published number), refined 3-5 times and run with every formulation that applies; the error
is the case's own ``reference`` (``summary.json``) unless stated.  Serial, one run at a time,
the form and kernel caches warmed by the first (coarsest) run of each series, which is run
twice.  Observed order: the least-squares slope of log(error) against log(h) (``h`` the mesh
size in units of the problem's length, or the load step for the homogeneous Cam-clay
triaxial).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from .report import fitted_order, loglog_panels, markdown_table, merge_rerun, write_csv
from .runner import run_one

ONE_PHASE = ("u", "u-p", "u-J", "u-J-p")
HYDRO = ("u-pw", "u-J-pw", "u-p'-pw")


@dataclass(frozen=True)
class Level:
    """One refinement: its size ``h`` and the overrides that make it."""

    h: float
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class Study:
    """A closed-form problem refined over ``levels`` with each of ``formulations``."""

    problem: str
    case: str
    measure: str
    formulations: tuple[str, ...]
    levels: tuple[Level, ...]
    #: the summary entry holding the error (dotted)
    error: str = "reference.relative_error"
    #: part of ``--quick`` (its first ``quick_levels`` levels, ``quick_formulations``)
    quick: bool = True
    quick_levels: int = 2
    refined: str = "h"


def quick_formulations(forms: tuple[str, ...]) -> tuple[str, ...]:
    """The short version's pair: the plain form and the first with J (the default family)."""
    with_j = [f for f in forms[1:] if "J" in f]
    return (forms[0], with_j[0]) if with_j else forms[:2]


def _mesh(values, key="mesh.size", extra=lambda v: ()) -> tuple[Level, ...]:
    return tuple(Level(h, (f"{key}={v}", *extra(v))) for h, v in values)


STUDIES = (
    Study("hencky_compression", "verification/hencky_compression",
          "sigma_yy at 50 % plane-strain compression (homogeneous: exact for P1)", ONE_PHASE,
          _mesh([(0.5, 0.5), (0.25, 0.25), (0.125, 0.125)])),
    Study("hencky_simple_shear", "verification/hencky_simple_shear",
          "sigma_xy at simple shear gamma = 1 (homogeneous)", ONE_PHASE,
          _mesh([(0.5, 0.5), (0.25, 0.25), (0.125, 0.125)])),
    Study("lame", "verification/thick_cylinder_lame",
          "Lame thick cylinder, bore displacement (p/E = 1e-7: linear)", ONE_PHASE,
          _mesh([(1 / n, 1 / n) for n in (5, 10, 20, 40)],
                extra=lambda v: ("parameters.pressure=0.001",))),
    Study("cylinder_large", "verification/thick_cylinder_large",
          "Hencky cylinder to a/a0 = 2, bore pressure (1-D shooting reference)", ONE_PHASE,
          _mesh([(1 / n, 1 / n) for n in (5, 10, 20, 40)])),
    Study("cavity_tresca", "verification/cavity_expansion",
          "Tresca cavity to a/a0 = 2, pressure (exact large strain)", ONE_PHASE,
          _mesh([(1 / n, n) for n in (2, 4, 8, 16, 32)], key="parameters.cells_per_radius"),
          quick_levels=3),
    Study("cook", "verification/cook", "Cook's membrane nu = 0.4999, tip (8.0 mm, published)",
          ONE_PHASE, _mesh([(1 / n, n) for n in (4, 8, 16, 32, 64)], key="mesh.divisions")),
    Study("prandtl", "verification/prandtl", "Prandtl footing q/Su = 2 + pi", ONE_PHASE,
          _mesh([(h, h) for h in (1 / 8, 1 / 16, 1 / 32)], key="mesh.size_near",
                extra=lambda v: (f"mesh.size={8 * v}",)),
          quick=False),
    Study("terzaghi", "verification/terzaghi", "Terzaghi, RMS pw error / q at T_v = 0.2",
          HYDRO,
          tuple(Level(0.05 / 2**k, (f"mesh.size={0.05 / 2**k}",
                                    f"loading.schedule.1.steps={50 * 2**k}"))
                for k in range(4))),
    Study("mandel", "verification/mandel", "Mandel, largest pw error / p0 (probes, all steps)",
          HYDRO,
          tuple(Level(0.05 / 2**k, (f"mesh.size={0.05 / 2**k}",
                                    f"loading.schedule.1.steps={10 * 2**k}",
                                    f"loading.schedule.2.steps={15 * 2**k}"))
                for k in range(4)),
          error="mandel.max_pressure_error", quick=False),
    Study("cam_clay_triaxial", "verification/cam_clay_block",
          "MCC drained triaxial, critical-state sigma_v (load step refined)", ("u", "u-J"),
          tuple(Level(1 / n, (f"loading.steps={n}",)) for n in (5, 10, 20, 40)),
          refined="dt"),
)  # fmt: skip


def select(quick: bool, problems: list[str] | None = None) -> list[Study]:
    """The studies to run (``problems`` filters by name)."""
    chosen = [s for s in STUDIES if problems is None or s.problem in problems]
    if problems:
        unknown = set(problems) - {s.problem for s in STUDIES}
        if unknown:
            from gpfem_fenicsx.case import CaseError

            names = ", ".join(s.problem for s in STUDIES)
            raise CaseError("--problem", f"unknown {sorted(unknown)}; choose from {names}")
    if quick:
        chosen = [s for s in chosen if s.quick or problems]
    return chosen


def run_accuracy(out: Path, quick: bool = False, problems: list[str] | None = None,
                 progress=print) -> list[dict]:  # fmt: skip
    """Run the studies; write ``accuracy.csv``, ``accuracy.md``, ``orders.csv`` and plots."""
    rows = []
    tic = time.perf_counter()
    for study in select(quick, problems):
        forms = quick_formulations(study.formulations) if quick else study.formulations
        levels = study.levels[: study.quick_levels] if quick else study.levels
        for form in forms:
            run_one(study.case, (f"formulation={form}", *levels[0].overrides))  # warm caches
            for k, level in enumerate(levels):
                run = run_one(study.case, (f"formulation={form}", *level.overrides))
                row = {
                    "problem": study.problem, "formulation": form, "level": k,
                    "h": level.h, "dofs": run.get("dofs"), "cells": run.get("cells"),
                    "steps": run.get("steps"), "newton": run.get("newton_iterations"),
                    "cutbacks": run.get("cutbacks"), "wall_time_s": run.get("wall_time"),
                    "solve_time_s": run.get("solve_time"),
                    "computed": run.get("reference.computed"),
                    "error": run.get(study.error) if run.converged else float("nan"),
                    "status": run.status,
                }  # fmt: skip
                rows.append(row)
                progress(f"  {study.problem:20s} {form:8s} h = {level.h:<9.4g} "
                         f"dofs {row['dofs']:>7} error {row['error']:.3e} "
                         f"{row['wall_time_s']:.2f} s [{run.status}]")  # fmt: skip
    seconds = time.perf_counter() - tic
    if problems:  # a partial re-run replaces those problems only
        rows, seconds = merge_rerun(out / "accuracy.json", rows, "problem",
                                    [s.problem for s in STUDIES], quick, seconds)  # fmt: skip
    orders = observed_orders(rows)
    write_outputs(out, rows, orders, quick, seconds)
    return rows


def observed_orders(rows: list[dict]) -> list[dict]:
    """Fitted order in h (and in dofs) of each problem and formulation."""
    out = []
    studies = {s.problem: s for s in STUDIES}
    for problem in dict.fromkeys(r["problem"] for r in rows):
        for form in dict.fromkeys(r["formulation"] for r in rows if r["problem"] == problem):
            sel = [r for r in rows if r["problem"] == problem and r["formulation"] == form]
            finest = sel[-1]
            out.append({
                "problem": problem, "formulation": form, "refined": studies[problem].refined,
                "order_h": fitted_order([r["h"] for r in sel], [r["error"] for r in sel]),
                "order_dofs": fitted_order([r["dofs"] for r in sel], [r["error"] for r in sel]),
                "finest_error": finest["error"], "finest_dofs": finest["dofs"],
                "finest_wall_time_s": finest["wall_time_s"],
            })  # fmt: skip
    return out


def write_outputs(out: Path, rows: list[dict], orders: list[dict], quick: bool,
                  seconds: float) -> None:  # fmt: skip
    """CSV, markdown and the two figures."""
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "accuracy.csv", rows)
    write_csv(out / "orders.csv", orders)
    titles = {s.problem: s.measure for s in STUDIES}
    loglog_panels(rows, "wall_time_s", "error", out / "accuracy_time.png",
                  "wall time (s, serial)", "error", titles=titles)  # fmt: skip
    loglog_panels(rows, "dofs", "error", out / "accuracy_dofs.png", "dofs", "error",
                  titles=titles)  # fmt: skip
    text = [f"# Accuracy{' (quick)' if quick else ''}\n",
            f"{len(rows)} runs in {seconds:.0f} s, serial.\n"]  # fmt: skip
    for problem in dict.fromkeys(r["problem"] for r in rows):
        text.append(f"\n## {problem}: {titles[problem]}\n\n")
        text.append(
            markdown_table(
                [r for r in rows if r["problem"] == problem],
                ["formulation", "h", "dofs", "steps", "newton", "cutbacks", "wall_time_s", "error"],
                ["formulation", "h", "dofs", "steps", "Newton", "cut-backs", "wall (s)", "error"],
            )
        )
    text.append("\n## Observed orders\n\n")
    text.append(
        markdown_table(
            orders,
            [
                "problem",
                "formulation",
                "refined",
                "order_h",
                "order_dofs",
                "finest_error",
                "finest_wall_time_s",
            ],
            [
                "problem",
                "formulation",
                "refined",
                "order in h",
                "order in dofs",
                "finest error",
                "finest wall (s)",
            ],
        )
    )
    (out / "accuracy.md").write_text("".join(text))
    (out / "accuracy.json").write_text(
        json.dumps({"quick": quick, "seconds": seconds, "rows": rows, "orders": orders}, indent=1)
    )
