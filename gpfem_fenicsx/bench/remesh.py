"""``gpfem bench remesh``: what PFEM remeshing adds to an exact large-strain answer.

The Tresca cavity of ``cases/verification/cavity_remesh`` (a quarter annulus expanded to
a/a0 = 2 in 60 steps, exact: ``analytical.tresca_cavity_expansion``) without remeshing and
with a forced remesh every 12, 3 and 1 steps (5, 20 and 60 remeshes, refinement and removal
on), for both history mappings, at two mesh sizes.  Per run: the cavity pressure error
against the exact value and the part remeshing adds (the error minus the error of the same
mesh without remeshing).  Writes ``remesh.csv``, ``remesh.md`` and ``remesh.png``.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .report import markdown_table, write_csv
from .runner import run_cli

CASE = "verification/cavity_remesh"
#: remeshes -> remeshing.every over the 60 steps (0: remeshing off)
SCHEDULE = {0: 0, 5: 12, 20: 3, 60: 1}
MAPPINGS = ("centroid", "least-squares")


def select(quick: bool) -> list[tuple[float, int, str]]:
    """(cells per a0 at the bore, planned remeshes, mapping) of each run."""
    sizes = (4.0,) if quick else (4.0, 8.0)
    runs = []
    for n in sizes:
        runs.append((n, 0, "centroid"))
        for count in SCHEDULE:
            if count == 0 or (quick and count != 20):
                continue
            for mapping in MAPPINGS if not quick else ("centroid",):
                runs.append((n, count, mapping))
    return runs


def _run(run: tuple[float, int, str], out: Path) -> dict:
    n, count, mapping = run
    folder = out / "runs" / f"a0_{n:g}_{count}_{mapping}"
    sets = [f"parameters.cells_per_radius={n:g}", f"remeshing.mapping={mapping}",
            "output.plots=false"]  # fmt: skip
    if count == 0:
        sets.append("remeshing.enabled=false")
    else:
        sets.append(f"remeshing.every={SCHEDULE[count]}")
    row = {"cells_per_a0": n, "planned_remeshes": count, "mapping": mapping,
           "exit_code": run_cli(CASE, sets, folder)}  # fmt: skip
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return {**row, "status": "crashed", "error": np.nan}
    ref = summary.get("reference", {})
    row.update(status=summary.get("status", "?"), remeshes=summary.get("remeshes"),
               cells=summary.get("cells"), pressure=ref.get("computed", np.nan),
               exact=ref.get("reference", np.nan), error=ref.get("relative_error", np.nan),
               wall_s=summary.get("wall_time"))  # fmt: skip
    return row


def run_remesh(out: Path, quick: bool = False, jobs: int = 2) -> list[dict]:
    """Run the study; write its CSV, markdown and plot into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    runs = sorted(select(quick), key=lambda r: (-r[0], -r[1]))
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        rows = list(pool.map(lambda r: _run(r, out), runs))
    for row in rows:
        base = [r for r in rows if r["cells_per_a0"] == row["cells_per_a0"]
                and r["planned_remeshes"] == 0]  # fmt: skip
        row["added_error"] = (row["error"] - base[0]["error"]) if base else np.nan
        print(f"  a0/{row['cells_per_a0']:g}, {row['planned_remeshes']} remeshes, "
              f"{row['mapping']}: error {row['error']:.3e}", flush=True)  # fmt: skip
    rows.sort(key=lambda r: (r["cells_per_a0"], r["mapping"], r["planned_remeshes"]))
    write_csv(out / "remesh.csv", rows)
    (out / "remesh.json").write_text(json.dumps({"quick": quick, "rows": rows}, indent=1))
    columns = ("cells_per_a0", "mapping", "planned_remeshes", "remeshes", "status", "cells",
               "pressure", "exact", "error", "added_error", "wall_s")  # fmt: skip
    (out / "remesh.md").write_text(
        "# Cavity expansion with forced remeshing: error against the exact answer\n\n"
        "`error`: |p - p_exact| / p_exact at a/a0 = 2; `added_error`: error minus the error "
        "of the same mesh without remeshing.\n\n" + markdown_table(rows, columns)
    )
    _plot(out, rows)
    return rows


def _plot(out: Path, rows: list[dict]) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2))
    ax = fig.add_subplot()
    for n in sorted({r["cells_per_a0"] for r in rows}):
        for mapping, style in zip(MAPPINGS, ("o-", "s--"), strict=True):
            sel = sorted((r["planned_remeshes"], r["error"]) for r in rows
                         if r["cells_per_a0"] == n and (r["mapping"] == mapping
                                                        or r["planned_remeshes"] == 0))  # fmt: skip
            if len(sel) > 1:
                ax.plot([max(k, 1) for k, _ in sel], [e for _, e in sel], style,
                        label=f"h = a0/{n:g}, {mapping}")  # fmt: skip
    ax.set_xscale("log")
    ax.set_xlabel("remeshes (0 plotted at 1)")
    ax.set_ylabel("cavity pressure error at a/a0 = 2")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "remesh.png", dpi=130)
