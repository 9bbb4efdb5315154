"""Error against run time of the hydro-mechanical forms on Terzaghi and Mandel.

For each of ``u-pw``, ``u-J-pw``, ``u-p'-pw`` and a sequence of refinements (mesh size and
time step halved together), runs ``cases/verification/terzaghi`` (error: RMS of (pw - exact)
/ q over the probes at T_v = 0.2) and ``cases/verification/mandel`` (error: the largest
|pw - exact| / p0 over the probes and steps), serially, one at a time.  Writes
``benchmarks/results/hydro.csv``, ``hydro.md`` and ``hydro.png`` (error against wall time and
against dofs, log-log).  The Kratos GeoMechanics reference for the Terzaghi column (40 cells,
dT_v = 0.01): RMS 0.0038 q in 1.35 s (references.md).
Usage: ``.venv/bin/python benchmarks/hydro.py [--levels N]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).parent / "results"
FORMS = ["u-pw", "u-J-pw", "u-p'-pw"]


def _run(problem: str, form: str, level: int) -> dict:
    out = Path(tempfile.mkdtemp(prefix="hydro_"))
    if problem == "terzaghi":  # level 1 = the Kratos comparison: 40 rows, dT_v = 0.01
        size, steps = 0.05 / 2**level, 50 * 2**level
        sets = [f"mesh.size={size}", f"loading.schedule.1.steps={steps}"]
    else:
        size, early, late = 0.05 / 2**level, 10 * 2**level, 15 * 2**level
        sets = [f"mesh.size={size}", f"loading.schedule.1.steps={early}",
                f"loading.schedule.2.steps={late}"]  # fmt: skip
    cmd = [
        str(Path(sys.executable).parent / "gpfem"),
        "run",
        f"verification/{problem}",
        "--out",
        str(out),
        "--set",
        f"formulation={form}",
        "--set",
        "output.plots=false",
    ]
    for s in sets:
        cmd += ["--set", s]
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise RuntimeError(f"{problem} {form} level {level}: {res.stderr[-1500:]}")
    s = json.loads((out / "summary.json").read_text())
    if problem == "terzaghi":
        error = s["terzaghi"]["Tv_0.2"]["rms_pressure_error"]
    else:
        error = s["mandel"]["max_pressure_error"]
    return {"problem": problem, "formulation": form, "level": level, "mesh_size": size,
            "steps": s["steps"], "cells": s["cells"], "dofs": s["dofs"], "error": error,
            "wall_s": round(s["wall_time"], 3), "solve_s": round(s["solve_time"], 3),
            "setup_s": round(s["setup_time"], 3)}  # fmt: skip


def fpl_figure() -> None:
    """Pore pressure along the bottom after Mandel's undrained step, with and without FPL.

    k = 1e-12 m^2/(Pa s), t* = 1e-12; written to ``hydro_fpl.png``.
    """
    import dataclasses
    import importlib.util

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gpfem_fenicsx.case import LoadedCase, PointProbe
    from gpfem_fenicsx.simulation import run_case

    path = ROOT / "cases" / "verification" / "mandel.py"
    spec = importlib.util.spec_from_file_location("mandel", path)
    mandel = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mandel)
    x = 0.025 * np.arange(41)
    fig, ax = plt.subplots(figsize=(7, 4))
    for fpl in (1.0, 0.0):
        case = mandel.case(early_steps=1, late_steps=1, undrained=1e-12, mobility=1e-12)
        probes = tuple(PointProbe(f"p{i}", xi, 0.0) for i, xi in enumerate(x))
        case = dataclasses.replace(
            case, output=dataclasses.replace(case.output, point_probes=probes, plots=False),
            hydraulics=dataclasses.replace(case.hydraulics, fpl=fpl),
        )  # fmt: skip
        case.validate()
        out = Path(tempfile.mkdtemp(prefix="fpl_"))
        row = run_case(LoadedCase(case=case, source=path), out).history[0]
        pw = np.array([row[f"pw_p{i}"] for i in range(x.size)]) / mandel.undrained_pressure()
        ax.plot(x, pw, "o-" if fpl else "s--", label="FPL" if fpl else "no stabilisation")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("x / a")
    ax.set_ylabel("pw / p0 after the undrained step")
    ax.set_title("Mandel, u-J-pw, first step t* = 1e-12: equal-order P1")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "hydro_fpl.png", dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", type=int, default=4)
    args = parser.parse_args()
    rows = []
    for problem in ("terzaghi", "mandel"):
        for form in FORMS:
            for level in range(args.levels):
                rows.append(_run(problem, form, level))
                print(rows[-1], flush=True)
    OUT.mkdir(exist_ok=True)
    with open(OUT / "hydro.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k])
                                for k in keys) + " |" for r in rows]  # fmt: skip
    (OUT / "hydro.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    for i, problem in enumerate(("terzaghi", "mandel")):
        for form in FORMS:
            sel = [r for r in rows if r["problem"] == problem and r["formulation"] == form]
            for j, x in enumerate(("wall_s", "dofs")):
                axes[i, j].loglog([r[x] for r in sel], [r["error"] for r in sel], "o-",
                                  label=form)  # fmt: skip
                axes[i, j].set_xlabel("wall time (s)" if x == "wall_s" else "dofs")
                axes[i, j].set_ylabel("RMS pw error / q" if i == 0 else "max pw error / p0")
                axes[i, j].set_title(problem)
                axes[i, j].grid(True, which="both", alpha=0.3)
        if problem == "terzaghi":
            axes[0, 0].plot([1.35], [0.0038], "k*", markersize=12, label="Kratos (40 cells)")
    for ax in axes.ravel():
        ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "hydro.png", dpi=120)
    fpl_figure()


if __name__ == "__main__":
    main()
