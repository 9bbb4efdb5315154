"""``gpfem bench stability``: the formulations on stiff and extreme cases.

Each scenario is a verification or application case pushed to an extreme by ``--set``
overrides, run with every formulation that applies.  Recorded: did it converge (the run
reached its final time), Newton iterations per step, step cut-backs, the pressure
oscillation indicator (``pressure_oscillation`` in summary.json: the RMS jump of the cell
pressure between neighbours over its RMS, about 2 for a checkerboard and near 0.1 for a
smooth field) and the final error against the case's closed form.  The recommendation
table picks, per scenario group, among the formulations that finished the most scenarios
and are within 20 % of the best worst error, the cheapest one (``recommend``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from .accuracy import HYDRO, ONE_PHASE, quick_formulations
from .report import markdown_table, merge_rerun, write_csv
from .runner import run_one

#: the cavity's Su and nu (cases/verification/cavity_expansion.py)
_CAVITY_NU = 0.49999


def _cavity_E(rigidity: float) -> float:
    return 2.0 * (1.0 + _CAVITY_NU) * rigidity  # Su = 1


@dataclass(frozen=True)
class Scenario:
    """One extreme setting of one case."""

    group: str
    name: str
    case: str
    overrides: tuple[str, ...]
    formulations: tuple[str, ...] = ONE_PHASE
    error: str = "reference.relative_error"
    quick: bool = False


CAVITY = ("parameters.cells_per_radius=8",)
PUNCH = ("mesh.size_near=0.0625", "mesh.size=0.5")
SCENARIOS = (
    # near incompressibility (Cook's membrane, 16 per side, against 8.0 mm)
    *(Scenario("incompressibility", f"Cook nu = {nu}", "verification/cook",
               ("mesh.divisions=16", f"parameters.nu={nu}"), quick=nu == 0.4999)
      for nu in (0.4999, 0.49999)),
    # rigidity index (the exact Tresca cavity, 8 cells per radius)
    *(Scenario("rigidity", f"cavity Ir = {ir}", "verification/cavity_expansion",
               (*CAVITY, f"material.E={_cavity_E(ir)}"), quick=ir == 500)
      for ir in (100, 500, 2000)),
    # large load steps
    *(Scenario("large steps", f"cavity to a/a0 = 2 in {n} step(s)",
               "verification/cavity_expansion", (*CAVITY, f"loading.steps={n}"),
               quick=n == 1)
      for n in (40, 4, 1)),
    *(Scenario("large steps", f"Prandtl in {n} step(s)", "verification/prandtl",
               (f"loading.steps={n}",))
      for n in (30, 3, 1)),
    # penalty factor over six orders (the contact-driven Prandtl punch, B/16 near the edge)
    *(Scenario("penalty", f"punch penalty = {p:g}", "verification/rigid_punch",
               (*PUNCH, f"contact.penalty={p:g}"), quick=p in (1e1, 1e4))
      for p in (1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6)),
    # Cam clay: normally and heavily overconsolidated (softening) drained triaxial
    *(Scenario("cam clay", f"MCC triaxial OCR = {ocr}", "verification/cam_clay_block",
               ("material.pc0=0", f"material.OCR={ocr}"), quick=ocr == 10)
      for ocr in (1, 2, 10)),
    # low permeability and tiny first steps (Mandel, undrained step t* and k)
    *(Scenario("low permeability", f"Mandel k = {k:g} m/s, first step t* = {t:g}{label}",
               "verification/mandel",
               (f"parameters.mobility={k / 9.81e3:.6g}",
                f"parameters.undrained={t:g}", *extra),
               HYDRO, error="mandel.max_pressure_error", quick=k == 1e-12 and not extra)
      for k, t, label, extra in ((1e-6, 1e-6, "", ()), (1e-12, 1e-6, "", ()),
                                 (1e-12, 1e-12, "", ()),
                                 (1e-12, 1e-12, ", FPL off", ("hydraulics.fpl=0",)))),
)  # fmt: skip

#: the heavily distorted mesh: the PFEM strip footing remeshed only below 2 degrees
DISTORTION = (
    Scenario("distortion", "footing to 0.3 B, remesh every 4 steps (default)", "strip_footing",
             ("parameters.penetration=0.3", "loading.steps=30")),
    Scenario("distortion", "footing to 0.3 B, remesh only below 2 deg", "strip_footing",
             ("parameters.penetration=0.3", "loading.steps=30", "remeshing.every=0",
              "remeshing.min_angle=2", "output.stop_min_angle=0.5")),
)  # fmt: skip


def select(quick: bool, groups: list[str] | None = None) -> list[Scenario]:
    """The scenarios to run (``groups`` filters by group name)."""
    chosen = [*SCENARIOS, *DISTORTION]
    if groups:
        known = {s.group for s in chosen}
        unknown = set(groups) - known
        if unknown:
            from gpfem_fenicsx.case import CaseError

            raise CaseError("--problem", f"unknown {sorted(unknown)}; choose from "
                            f"{', '.join(sorted(known))}")  # fmt: skip
        chosen = [s for s in chosen if s.group in groups]
    if quick:
        chosen = [s for s in chosen if s.quick]
    return chosen


def run_stability(out: Path, quick: bool = False, groups: list[str] | None = None,
                  progress=print) -> list[dict]:  # fmt: skip
    """Run the scenarios; write ``stability.csv``, ``stability.md`` and ``stability.json``."""
    rows, tic = [], time.perf_counter()
    for scenario in select(quick, groups):
        forms = quick_formulations(scenario.formulations) if quick else scenario.formulations
        for form in forms:
            run = run_one(scenario.case, (f"formulation={form}", *scenario.overrides))
            steps = run.get("steps", 0) or 0
            row = {
                "group": scenario.group, "scenario": scenario.name, "formulation": form,
                "converged": run.converged, "status": run.status, "steps": steps,
                "newton_per_step": run.get("newton_iterations") / steps if steps else math.nan,
                "cutbacks": run.get("cutbacks"),
                "oscillation": run.get("pressure_oscillation"),
                "value": run.get("reference.computed"),
                "error": run.get(scenario.error) if run.converged else math.nan,
                "headline": run.get("bearing_factor"),
                "wall_time_s": run.get("wall_time"), "dofs": run.get("dofs"),
                "min_angle": run.get("final.min_angle"),
            }  # fmt: skip
            rows.append(row)
            progress(f"  {scenario.name:48s} {form:8s} "
                     f"{'ok ' if run.converged else 'FAIL'} "
                     f"newton/step {row['newton_per_step']:.2f} cut-backs {row['cutbacks']} "
                     f"error {row['error']:.2e} {row['wall_time_s']:.1f} s")  # fmt: skip
    seconds = time.perf_counter() - tic
    if groups:  # a partial re-run replaces those groups only
        order = list(dict.fromkeys(s.group for s in (*SCENARIOS, *DISTORTION)))
        rows, seconds = merge_rerun(out / "stability.json", rows, "group", order, quick,
                                    seconds)  # fmt: skip
    _distortion_errors(rows)
    advice = recommend(rows)
    write_outputs(out, rows, advice, quick, seconds)
    return rows


def _distortion_errors(rows: list[dict]) -> None:
    """Error of the distorted-mesh runs: the bearing factor against the default remeshing.

    They have no closed form; the reference is the same formulation's run remeshed every 4
    steps (relative difference).
    """
    reference = DISTORTION[0].name
    base = {r["formulation"]: r["headline"] for r in rows if r["scenario"] == reference}
    for r in rows:
        if r["group"] == "distortion" and r["converged"] and _finite(base.get(r["formulation"])):
            r["error"] = abs(r["headline"] / base[r["formulation"]] - 1.0)


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def recommend(rows: list[dict], tie: float = 1.2) -> list[dict]:
    """Per group, the formulation to use.

    Among the formulations that failed the fewest scenarios, those whose worst error is
    within ``tie`` times the smallest worst error count as equally accurate; of these the
    one with the least total wall time is chosen.
    """
    out = []
    for group in dict.fromkeys(r["group"] for r in rows):
        sel = [r for r in rows if r["group"] == group]
        stats = []
        for form in dict.fromkeys(r["formulation"] for r in sel):
            mine = [r for r in sel if r["formulation"] == form]
            failures = sum(not r["converged"] for r in mine)
            if failures == len(mine):
                continue
            errors = [r["error"] for r in mine if _finite(r["error"])]
            done = [r for r in mine if r["converged"]]
            stats.append({"form": form, "failures": failures,
                          "worst": max(errors) if errors else 0.0,
                          "newton": sum(r["newton_per_step"] for r in done) / len(done),
                          "wall": sum(r["wall_time_s"] for r in done)})  # fmt: skip
        best = None
        if stats:
            fewest = min(s["failures"] for s in stats)
            robust = [s for s in stats if s["failures"] == fewest]
            floor = min(s["worst"] for s in robust)
            accurate = [s for s in robust if s["worst"] <= tie * floor]
            best = min(accurate, key=lambda s: s["wall"])
        failed = [f"{r['formulation']} ({r['scenario']})" for r in sel if not r["converged"]]
        out.append({
            "group": group, "use": best["form"] if best else "none converged",
            "worst_error": best["worst"] if best else math.nan,
            "newton_per_step": best["newton"] if best else math.nan,
            "wall_time_s": best["wall"] if best else math.nan,
            "failed": ", ".join(failed) if failed else "none",
        })  # fmt: skip
    return out


def write_outputs(out: Path, rows: list[dict], advice: list[dict], quick: bool,
                  seconds: float) -> None:  # fmt: skip
    """CSV, markdown (per group, then the recommendation) and JSON."""
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "stability.csv", rows)
    text = [f"# Stability{' (quick)' if quick else ''}\n",
            f"{len(rows)} runs in {seconds:.0f} s, serial.\n"]  # fmt: skip
    text.append(
        "Newton/step: all iterations (failed attempts included) over the converged steps.\n"
    )
    columns = ["scenario", "formulation", "converged", "newton_per_step", "cutbacks",
               "oscillation", "error", "wall_time_s"]  # fmt: skip
    headers = ["scenario", "formulation", "converged", "Newton/step", "cut-backs",
               "p oscillation", "error", "wall (s)"]  # fmt: skip
    for group in dict.fromkeys(r["group"] for r in rows):
        sel = [r for r in rows if r["group"] == group]
        text.append(f"\n## {group}\n\n")
        if group == "distortion":
            text.append(markdown_table(sel, [*columns[:6], "headline", "error", "min_angle",
                                             "wall_time_s"],
                                       [*headers[:6], "bearing factor",
                                        "difference from default remeshing",
                                        "final min angle", "wall (s)"]))  # fmt: skip
        else:
            text.append(markdown_table(sel, columns, headers))
    text.append("\n## Which formulation to use when\n\n")
    text.append(
        f"Fewest unfinished runs first; worst errors within {1.2:g} times the best "
        "count as equal, and then the cheapest (total wall time) is chosen.\n\n"
    )
    text.append(markdown_table(advice, ["group", "use", "worst_error", "newton_per_step",
                                        "wall_time_s", "failed"],
                               ["case family", "use", "its worst error", "Newton/step",
                                "its wall time (s)", "runs that did not finish"]))  # fmt: skip
    (out / "stability.md").write_text("".join(text))
    (out / "stability.json").write_text(
        json.dumps({"quick": quick, "seconds": seconds, "rows": rows, "advice": advice}, indent=1)
    )
