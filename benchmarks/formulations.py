"""Error against run time of the one-phase formulations: Cook's membrane and Prandtl.

For each formulation (u, u-p, u-J, u-J-p) and 3-4 meshes, run
* Cook's membrane (nu = 0.4999, linearised): tip displacement against 8.0 mm
  (references.md; small-strain converged value), divisions 8, 16, 32, 64 per side;
* the small-deformation Prandtl footing (E/Su = 1e4, nu = 0.495): q/Su at w/B = 0.003 against
  2 + pi, graded gmsh meshes with h = B/8, B/16, B/32 (B/64 with ``--full``) near the footing.
Wall time is the run's own (``summary.json``: set-up, solve and output; no interpreter
start-up, form and kernel caches warmed by a tiny run first), serial, one machine.  Writes
``benchmarks/results/formulations.csv`` and ``.png`` (log-log error against wall time, one
panel per problem) and prints a markdown table.
Usage: ``.venv/bin/python benchmarks/formulations.py [--full]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).parent / "results"
FORMS = ("u", "u-p", "u-J", "u-J-p")
PRANDTL = 2.0 + math.pi


def _run(case: str, sets: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(Path(sys.executable).parent / "gpfem"), "run", case, "--out", tmp]
        for s in [*sets, "output.fields_every=0", "output.plots=false"]:
            cmd += ["--set", s]
        res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        summary = json.loads((Path(tmp) / "summary.json").read_text())
        summary["exit"] = res.returncode
        return summary


def _row(problem: str, form: str, mesh: str, s: dict, scale: float = 1.0) -> dict:
    """One table row from a run's summary (value scaled, e.g. m -> mm)."""
    ref = s.get("reference", {})
    return {"problem": problem, "formulation": form, "mesh": mesh, "dofs": s["dofs"],
            "value": ref.get("computed", float("nan")) * scale,
            "error": ref.get("relative_error", float("nan")), "wall_time_s": s["wall_time"],
            "newton": s["newton_iterations"], "cutbacks": s["cutbacks"],
            "oscillation": s.get("pressure_oscillation")}  # fmt: skip


def cook(divisions) -> list[dict]:
    rows = []
    for form in FORMS:
        _run("verification/cook", [f"formulation={form}", "mesh.divisions=4"])  # warm the caches
        for n in divisions:
            s = _run("verification/cook", [f"formulation={form}", f"mesh.divisions={n}"])
            rows.append(_row("cook", form, f"{n} per side", s, scale=1e3))
            print(
                f"  cook {form:6s} {n:3d}: {rows[-1]['value']:.4f} mm  err {rows[-1]['error']:.3e}"
                f"  {s['wall_time']:.2f} s"
            )
    return rows


def prandtl(sizes) -> list[dict]:
    rows = []
    for form in FORMS:
        _run("verification/prandtl", [f"formulation={form}", "loading.steps=1"])  # warm caches
        for h in sizes:
            sets = [f"formulation={form}", f"mesh.size_near={h}", f"mesh.size={8 * h}"]
            s = _run("verification/prandtl", sets)
            rows.append(_row("prandtl", form, f"h = B/{round(1 / h)}", s))
            print(
                f"  prandtl {form:6s} B/{round(1 / h):3d}: q/Su {rows[-1]['value']:.4f}"
                f"  err {rows[-1]['error']:.3e}  {s['wall_time']:.2f} s"
            )
    return rows


def richardson(rows: list[dict]) -> list[dict]:
    """Observed order and extrapolated value from the three finest meshes of each series."""
    out = []
    for problem in ("cook", "prandtl"):
        for form in FORMS:
            v = [r["value"] for r in rows if r["problem"] == problem and r["formulation"] == form]
            if len(v) < 3 or any(math.isnan(x) for x in v[-3:]):
                continue
            a, b, c = v[-3:]
            d1, d2 = b - a, c - b
            if d2 == 0 or d1 / d2 <= 1:
                continue
            order, estimate = math.log(d1 / d2, 2), c + d2 / (d1 / d2 - 1)
            out.append({"problem": problem, "formulation": form, "order": order,
                        "estimate": estimate})  # fmt: skip
    return out


def _plot(rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, problem, title in zip(axes, ("cook", "prandtl"),
                                  ("Cook's membrane, tip displacement", "Prandtl, q/Su"),
                                  strict=True):  # fmt: skip
        for form in FORMS:
            sel = [r for r in rows if r["problem"] == problem and r["formulation"] == form]
            ax.loglog([r["wall_time_s"] for r in sel], [r["error"] for r in sel], "o-",
                      label=form)  # fmt: skip
        ax.set_xlabel("wall time (s, serial)")
        ax.set_ylabel("relative error")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "formulations.png", dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="add Prandtl h = B/64")
    args = parser.parse_args()
    print("Cook's membrane")
    rows = cook((8, 16, 32, 64))
    print("Prandtl")
    sizes = (0.125, 0.0625, 0.03125) + ((0.015625,) if args.full else ())
    rows += prandtl(sizes)
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "formulations.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    _plot(rows)
    keys = list(rows[0])
    print("\n| " + " | ".join(keys) + " |\n|" + "---|" * len(keys))
    for r in rows:
        cells = [f"{v:.4g}" if isinstance(v, float) else str(v) for v in r.values()]
        print("| " + " | ".join(cells) + " |")
    print("\n| problem | formulation | observed order | Richardson estimate |\n|---|---|---|---|")
    for r in richardson(rows):
        print(f"| {r['problem']} | {r['formulation']} | {r['order']:.2f} | {r['estimate']:.4f} |")


if __name__ == "__main__":
    main()
