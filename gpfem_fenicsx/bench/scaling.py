"""``gpfem bench scaling``: wall time per step and its split against dofs; 1 and 2 ranks.

The problem is the PFEM strip footing (Tresca, penalty contact, remeshing every other step
with the history transfer), meshed uniformly at h (mesh.size = size_near = remeshing.min_size
= h) and pushed by 2 h in 4 steps (half a cell per step at every size, so the work per step
is alike: the soil yields under the edge and no step needs a cut-back), so that every phase
runs: kernel, assembly, linear solve (MUMPS), remesh, transfer, the rebuild of the mesh
epoch, output.  Each size runs in
its own process under ``mpiexec -n N`` (the per-phase seconds are the largest over the
ranks, ``timing.breakdown``).  At the two largest sizes up to 5e5 dofs the form ``u`` runs
with MUMPS and with the ``gamg`` preset (GMRES + smoothed aggregation), the comparison an
iterative preset needs.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gpfem_fenicsx.timing import PARTS

from .report import markdown_table, write_csv

SIZES = (0.25, 0.125, 0.0625, 0.03125, 0.015625, 0.0093)
BASE = ("remeshing.every=2", "output.fields_every=0", "output.plots=false")
#: the solver comparison runs at the two largest sizes up to this many dofs
SOLVER_MAX_DOFS = 5e5
SPLIT = (*PARTS, "other")


def estimated_dofs(h: float, formulation: str = "u-J") -> float:
    """About 3 dofs per node (u-J: 2 + 1) on the 5 B x 5 B half domain, nodes ~ A / (0.87 h^2)."""
    per_node = {"u": 2, "u-J": 3, "u-p": 3, "u-J-p": 4}.get(formulation, 3)
    return per_node * 25.0 / (0.866 * h * h)


def _run(h: float, ranks: int, steps: int, extra: tuple[str, ...] = ()) -> dict:
    gpfem = str(Path(sys.executable).parent / "gpfem")
    with tempfile.TemporaryDirectory(prefix="gpfem_scaling_") as tmp:
        cmd = [gpfem, "run", "strip_footing", "--out", tmp]
        for s in (*BASE, f"loading.steps={steps}", f"mesh.size={h}", f"mesh.size_near={h}",
                  f"remeshing.min_size={h}", f"parameters.penetration={2 * h}",
                  *extra):  # fmt: skip
            cmd += ["--set", s]
        if ranks > 1:
            mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent))
            cmd = [mpiexec or "mpiexec", "-n", str(ranks), *cmd]
        env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
        tic = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, env=env)
        process = time.perf_counter() - tic
        path = Path(tmp) / "summary.json"
        summary = json.loads(path.read_text()) if path.exists() else {}
    summary["process_time"] = process
    summary["returncode"] = res.returncode
    if res.returncode not in (0, 3):
        summary["stderr"] = res.stderr[-400:]
    return summary


def _row(h, ranks, solver, form, s: dict) -> dict:
    steps = s.get("steps") or 0
    parts = s.get("timings", {})
    stepping = s.get("wall_time", math.nan) - parts.get("setup", 0.0)
    row = {"h": h, "ranks": ranks, "formulation": form, "linear_solver": solver,
           "dofs": s.get("dofs", math.nan), "cells": s.get("cells", math.nan),
           "steps": steps, "newton": s.get("newton_iterations", math.nan),
           "remeshes": s.get("remeshes", math.nan), "status": s.get("status", "failed"),
           "wall_time_s": s.get("wall_time", math.nan), "process_time_s": s["process_time"],
           "per_step_s": stepping / steps if steps else math.nan}  # fmt: skip
    for name in SPLIT:
        row[f"{name}_s"] = parts.get(name, math.nan) / (steps if name != "setup" else 1)
    return row


def run_scaling(out: Path, quick: bool = False, ranks=(1, 2), max_dofs: float | None = None,
                progress=print) -> list[dict]:  # fmt: skip
    """Run the size sweep on each rank count, then the solver comparison; write the tables."""
    limit = max_dofs if max_dofs is not None else (1.5e4 if quick else 1.1e6)
    sizes = [h for h in SIZES if estimated_dofs(h) <= limit]
    steps = 4
    rows, tic = [], time.perf_counter()
    for h in sizes:
        for n in ranks:
            s = _run(h, n, steps)
            rows.append(_row(h, n, "mumps", "u-J", s))
            write_outputs(out, rows, quick, time.perf_counter() - tic)  # so far
            r = rows[-1]
            progress(
                f"  h = {h:<8g} ranks {n}  dofs {r['dofs']:>8}  {r['per_step_s']:.3f} s/step "
                f"(kernel {r['kernel_s']:.3f}, assembly {r['assembly_s']:.3f}, solve "
                f"{r['linear_solve_s']:.3f}, remesh {r['remesh_s']:.3f}) [{r['status']}]"
            )
    compared = [h for h in sizes if estimated_dofs(h, "u") <= SOLVER_MAX_DOFS][-2:]
    for h in compared:  # the iterative preset against MUMPS on the displacement form
        for solver in ("mumps", "gamg"):
            s = _run(h, 1, steps, ("formulation=u", f"solver.linear_solver={solver}"))
            rows.append(_row(h, 1, solver, "u", s))
            write_outputs(out, rows, quick, time.perf_counter() - tic)  # so far
            r = rows[-1]
            progress(
                f"  h = {h:<8g} u, {solver:6s} dofs {r['dofs']:>8}  {r['per_step_s']:.3f} "
                f"s/step (solve {r['linear_solve_s']:.3f}) [{r['status']}]"
            )
    write_outputs(out, rows, quick, time.perf_counter() - tic)
    return rows


def speedups(rows: list[dict]) -> list[dict]:
    """Per size: serial and parallel time per step of the u-J sweep, and the speed-up."""
    out = []
    sweep = [r for r in rows if r["formulation"] == "u-J"]
    for h in dict.fromkeys(r["h"] for r in sweep):
        by_rank = {r["ranks"]: r for r in sweep if r["h"] == h}
        if 1 not in by_rank:
            continue
        base = by_rank[1]
        for n, r in sorted(by_rank.items()):
            if n == 1:
                continue
            out.append({"h": h, "dofs": base["dofs"], "ranks": n,
                        "serial_s_per_step": base["per_step_s"], "s_per_step": r["per_step_s"],
                        "speedup": base["per_step_s"] / r["per_step_s"],
                        "efficiency": base["per_step_s"] / r["per_step_s"] / n})  # fmt: skip
    return out


def write_outputs(out: Path, rows: list[dict], quick: bool, seconds: float) -> None:
    """CSV, markdown, JSON and the two figures."""
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "scaling.csv", rows)
    strong = speedups(rows)
    cols = ["ranks", "dofs", "cells", "steps", "newton", "per_step_s",
            *[f"{p}_s" for p in SPLIT if p != "setup"], "setup_s"]  # fmt: skip
    heads = ["ranks", "dofs", "cells", "steps", "Newton", "s/step",
             *[p.replace("_", " ") for p in SPLIT if p != "setup"], "set-up (s)"]  # fmt: skip
    text = [f"# Scaling{' (quick)' if quick else ''}\n",
            f"{len(rows)} runs in {seconds:.0f} s.  Seconds per step (set-up: per run).\n",
            "\n## Time per step and its split (u-J, MUMPS)\n\n",
            markdown_table([r for r in rows if r["formulation"] == "u-J"], cols, heads),
            "\n## Strong scaling\n\n",
            markdown_table(strong, ["dofs", "ranks", "serial_s_per_step", "s_per_step",
                                    "speedup", "efficiency"],
                           ["dofs", "ranks", "serial s/step", "s/step", "speed-up",
                            "efficiency"]),
            "\n## Iterative preset against MUMPS (formulation u, serial)\n\n",
            markdown_table([r for r in rows if r["formulation"] == "u"],
                           ["linear_solver", "dofs", "steps", "newton", "per_step_s",
                            "linear_solve_s", "status"],
                           ["linear solver", "dofs", "steps", "Newton", "s/step",
                            "linear solve (s/step)", "status"])]  # fmt: skip
    (out / "scaling.md").write_text("".join(text))
    (out / "scaling.json").write_text(
        json.dumps({"quick": quick, "seconds": seconds, "rows": rows, "strong": strong}, indent=1)
    )
    _plot(out, rows)


def _plot(out: Path, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    sweep = [r for r in rows if r["formulation"] == "u-J"]
    for n in sorted({r["ranks"] for r in sweep}):
        sel = [r for r in sweep if r["ranks"] == n and r["per_step_s"] > 0]
        left.loglog([r["dofs"] for r in sel], [r["per_step_s"] for r in sel], "o-",
                    label=f"{n} rank{'s' if n > 1 else ''}")  # fmt: skip
    for solver in ("mumps", "gamg"):
        sel = [r for r in rows if r["formulation"] == "u" and r["linear_solver"] == solver]
        if sel:
            left.loglog([r["dofs"] for r in sel], [r["per_step_s"] for r in sel], "s--",
                        label=f"u, {solver}, 1 rank")  # fmt: skip
    left.set_xlabel("dofs")
    left.set_ylabel("wall time per step (s)")
    left.grid(True, which="both", alpha=0.3)
    left.legend(fontsize=8)
    serial = [r for r in sweep if r["ranks"] == 1]
    parts = [p for p in SPLIT if p != "setup"]
    bottom = np.zeros(len(serial))
    labels = [f"{r['dofs']:.0f}" for r in serial]
    for p in parts:
        values = np.array([r[f"{p}_s"] / r["per_step_s"] if r["per_step_s"] else 0.0
                           for r in serial])  # fmt: skip
        right.bar(labels, values, bottom=bottom, label=p.replace("_", " "))
        bottom += values
    right.set_xlabel("dofs (serial)")
    right.set_ylabel("share of the time per step")
    right.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=110)
    plt.close(fig)
