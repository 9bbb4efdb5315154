"""PFEM strip footing to z/B = 1: the seed's PFEM_F cases, Nc, particle counts, drops, time.

Runs ``cases/strip_footing`` with remeshing (smooth footing, Tresca, Ir = 33) for the seed's
combinations of formulation, mapping and mesh (PFEM_F_1..5: u / u-p, centroid / least
squares, coarse h = B/16 / extra-coarse h = B/8 at the footing edge) plus the default u-J,
two runs at a time (one core each).  Writes ``benchmarks/results/pfem_footing.csv``, a
markdown table (``pfem_footing.md``) and the load-displacement curves with the remeshes
marked (``pfem_footing.png``).  The largest drop of Nc in the step right after a remesh is
the quantity the issue bounds (2 %).
Usage: ``.venv/bin/python benchmarks/pfem_footing.py [--only NAME ...] [-n RANKS]``; the
seed's PFEM_F_2 resolution (14,210 cells, about 2 min each on 2 ranks):
``--only "u-J centroid seed resolution" "u-p centroid seed resolution" -n 2``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).parent / "results"
XCOARSE = ["mesh.size_near=0.125", "remeshing.min_size=0.125"]
COARSE = ["mesh.size_near=0.0625", "remeshing.min_size=0.0625"]
RUNS = {  # name: (formulation, mapping, mesh, seed's case)
    "u-J centroid x-coarse": ("u-J", "centroid", XCOARSE, "-"),
    "u centroid x-coarse": ("u", "centroid", XCOARSE, "-"),
    "u-p centroid x-coarse": ("u-p", "centroid", XCOARSE, "PFEM_F_3"),
    "u-p least-squares x-coarse": ("u-p", "least-squares", XCOARSE, "PFEM_F_4"),
    "u-J least-squares x-coarse": ("u-J", "least-squares", XCOARSE, "-"),
    "u-J centroid coarse": ("u-J", "centroid", COARSE, "-"),
    "u-p centroid coarse": ("u-p", "centroid", COARSE, "PFEM_F_2"),
    "u-p least-squares coarse": ("u-p", "least-squares", COARSE, "-"),
    "u centroid coarse": ("u", "centroid", COARSE, "PFEM_F_1"),
}
#: the seed's PFEM_F_2 element count (about 14,400 cells): h = B/32 at the edge, B/12.5 far
SEED_RESOLUTION = ["mesh.size_near=0.03125", "remeshing.min_size=0.03125", "mesh.size=0.08"]
FINE_RUNS = {
    "u-J centroid seed resolution": ("u-J", "centroid", SEED_RESOLUTION, "-"),
    "u-p centroid seed resolution": ("u-p", "centroid", SEED_RESOLUTION, "PFEM_F_2"),
}
RUNS.update(FINE_RUNS)


def _run(name: str, ranks: int) -> dict:
    form, mapping, mesh, _ = RUNS[name]
    out = Path(tempfile.mkdtemp(prefix="pfem_"))
    cmd = [str(Path(sys.executable).parent / "gpfem"), "run", "strip_footing", "--out", str(out)]
    if ranks > 1:
        cmd = ["mpiexec", "-n", str(ranks), *cmd]
    for s in [f"formulation={form}", f"remeshing.mapping={mapping}", *mesh,
              "output.fields_every=0", "output.plots=false"]:  # fmt: skip
        cmd += ["--set", s]
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    env["PATH"] = f"{Path(sys.executable).parent}:{env.get('PATH', '')}"
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
    if not (out / "summary.json").exists():
        raise RuntimeError(f"{name}: no summary.json; stderr:\n{res.stderr[-2000:]}")
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    return {"name": name, "summary": summary, "rows": rows}


def _drops(rows):
    nc = np.array([float(r["force"]) for r in rows])
    remeshed = np.array([int(r["remeshed"]) for r in rows])
    change = np.diff(nc) / nc[:-1]
    after = remeshed[:-1] == 1
    return 100 * change[after].min(initial=0.0), 100 * change.min(initial=0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None)
    parser.add_argument("-n", "--ranks", type=int, default=1)
    args = parser.parse_args()
    names = args.only or [name for name in RUNS if name not in FINE_RUNS]
    workers = 1 if args.ranks > 1 else 2

    def attempt(name):
        try:
            return _run(name, args.ranks)
        except RuntimeError as err:  # a failed run is reported, not fatal
            print(err, file=sys.stderr)
            return None

    with ThreadPoolExecutor(workers) as pool:
        results = [r for r in pool.map(attempt, names) if r is not None]
    OUT.mkdir(exist_ok=True)
    table = []
    for r in results:
        s, rows = r["summary"], r["rows"]
        after, worst = _drops(rows)
        table.append({
            "run": r["name"], "seed_case": RUNS[r["name"]][3], "status": s["status"],
            "depth_over_B": round(s.get("depth_over_B", 0.0), 3),
            "Nc": round(s.get("bearing_factor", float("nan")), 3),
            "initial_cells": s["initial_cells"], "final_cells": s["cells"],
            "initial_nodes": s["initial_nodes"], "final_nodes": s["nodes"],
            "dofs_final": s["dofs"], "remeshes": s["remeshes"], "steps": s["steps"],
            "cutbacks": s["cutbacks"], "worst_drop_after_remesh_pct": round(after, 2),
            "worst_drop_pct": round(worst, 2),
            "imbalance_max": f"{s['remesh_imbalance_max']:.2e}",
            "wall_s": round(s["wall_time"], 1), "ranks": s["ranks"],
        })  # fmt: skip
    suffix = "" if args.ranks == 1 else f"_np{args.ranks}"
    with open(OUT / f"pfem_footing{suffix}.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows(table)
    lines = ["| " + " | ".join(table[0]) + " |", "|" + "---|" * len(table[0])]
    lines += ["| " + " | ".join(str(v) for v in row.values()) + " |" for row in table]
    (OUT / f"pfem_footing{suffix}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    for r in results:
        rows = r["rows"]
        z = np.array([float(x["displacement"]) for x in rows])
        nc = np.array([float(x["force"]) for x in rows]) / 1.0e3
        rem = np.array([int(x["remeshed"]) for x in rows]) == 1
        (line,) = ax.plot(z, nc, lw=1.2, label=r["name"])
        ax.plot(z[rem], nc[rem], ".", color=line.get_color(), ms=3)
    ax.axhline(7.16, color="k", ls="--", lw=0.8, label="G-PFEM PFEM_F_5 (7.16)")
    ax.axhspan(6.73, 11.38, color="0.9", label="Kardani et al 2014 EALE (6.73-11.38)")
    ax.set_xlabel("z / B")
    ax.set_ylabel("Nc = F / (B Su)")
    ax.set_ylim(0.0, 14.0)  # locked `u` spikes far above after some remeshes
    ax.set_xlim(0, 1)
    ax.legend(fontsize=7)
    ax.set_title("PFEM strip footing (smooth, Tresca, Ir = 33); dots: remeshes")
    fig.tight_layout()
    fig.savefig(OUT / f"pfem_footing{suffix}.png", dpi=130)


if __name__ == "__main__":
    main()
