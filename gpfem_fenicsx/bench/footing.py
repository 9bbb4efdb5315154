"""``gpfem bench footing``: mesh convergence of the deep strip footing's Nc to z/B = 1.

Runs ``cases/strip_footing`` (Tresca, Ir = 33, remeshing on) for each footing condition --
the rigid body in contact, smooth or rough (adhesion), and the benchmark's prescribed base,
rough or smooth (``parameters.footing``) -- at h = B/8, B/16 and B/32 at the footing edge
(``remeshing.min_size`` = h, so the refinement makes cells of that size where the soil
yields), with u-J and both history mappings, and u-p at the two coarser sizes.  Two runs at a
time, one core each, each in its own process (``gpfem run``).

Per run: Nc = F / (B Su) at z/B = 0.25, 0.5 and 1, the largest one-step drop of Nc, cells,
remeshes and wall time.  Writes ``footing.csv``, ``footing.md`` (a table and Nc(z/B = 1)
against h per condition), ``footing_convergence.png`` (Nc(z/B = 1) against h) and
``footing_curves.png`` (Nc against z/B at the finest mesh).
"""

from __future__ import annotations

import csv
import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .report import markdown_table, write_csv
from .runner import run_cli

CONDITIONS = {  # name: overrides
    "contact smooth": (),
    "contact rough": ("contact.bodies.0.friction=adhesion",),
    "prescribed rough": ("parameters.footing=prescribed",),
    "prescribed smooth": ("parameters.footing=prescribed_smooth",),
}
SIZES = {  # edge size h / B: overrides (the far field stays at 0.5 B)
    8: (),
    16: ("mesh.size_near=0.0625", "remeshing.min_size=0.0625"),
    32: ("mesh.size_near=0.03125", "remeshing.min_size=0.03125", "mesh.size=0.25"),
}
DEPTHS = (0.25, 0.5, 1.0)
PUBLISHED = {"G-PFEM (rough, prescribed)": 7.16, "Kardani et al EALE 21-noded": 6.73}


@dataclass(frozen=True)
class FootingRun:
    """One run of the study."""

    condition: str
    divisions: int  # B / h at the edge
    formulation: str
    mapping: str

    @property
    def label(self) -> str:
        """The run in words."""
        return f"{self.condition}, B/{self.divisions}, {self.formulation}, {self.mapping}"

    @property
    def folder(self) -> str:
        """Its folder name under ``runs/``."""
        return "_".join([self.condition.replace(" ", "-"), f"B{self.divisions}",
                         self.formulation, self.mapping])  # fmt: skip

    def overrides(self) -> list[str]:
        """The ``--set`` overrides of the run."""
        return [*CONDITIONS[self.condition], *SIZES[self.divisions],
                f"formulation={self.formulation}", f"remeshing.mapping={self.mapping}",
                "output.fields_every=0", "output.plots=false"]  # fmt: skip


def select(quick: bool) -> list[FootingRun]:
    """The study's runs (``quick``: B/8 only, u-J centroid)."""
    runs = []
    for condition in CONDITIONS:
        for n in SIZES:
            if quick and n != 8:
                continue
            runs.append(FootingRun(condition, n, "u-J", "centroid"))
            if quick:
                continue
            runs.append(FootingRun(condition, n, "u-J", "least-squares"))
            if n <= 16:
                runs.append(FootingRun(condition, n, "u-p", "centroid"))
    return runs


def _run(run: FootingRun, out: Path) -> dict:
    folder = out / "runs" / run.folder
    exit_code = run_cli("strip_footing", run.overrides(), folder)
    row = {"condition": run.condition, "h": f"B/{run.divisions}", "divisions": run.divisions,
           "formulation": run.formulation, "mapping": run.mapping,
           "exit_code": exit_code}  # fmt: skip
    try:
        summary = json.loads((folder / "summary.json").read_text())
        with open(folder / "history.csv") as fh:
            history = list(csv.DictReader(fh))
    except (OSError, ValueError):
        return {**row, "status": "crashed", **{f"Nc(z/B={z:g})": np.nan for z in DEPTHS}}
    z = np.array([float(r["displacement"]) for r in history])
    nc = np.array([float(r["force"]) for r in history]) / 1.0e3
    for depth in DEPTHS:
        reached = z.size and z[-1] >= depth - 1e-9
        row[f"Nc(z/B={depth:g})"] = float(np.interp(depth, z, nc)) if reached else np.nan
    change = np.diff(nc) / np.maximum(np.abs(nc[:-1]), 1e-12) if nc.size > 1 else np.zeros(1)
    k = int(np.argmin(change))
    row.update(status=summary.get("status", "?"), largest_drop=max(float(-change.min()), 0.0),
               drop_at=float(z[k + 1]) if z.size > 1 else np.nan, depth_reached=float(z[-1]),
               cells=summary.get("cells"), remeshes=summary.get("remeshes"),
               wall_s=summary.get("wall_time"))  # fmt: skip
    np.save(folder / "curve.npy", np.stack([z, nc], 1))
    return row


def run_footing(out: Path, quick: bool = False, jobs: int = 2) -> list[dict]:
    """Run the study; write its CSV, markdown and plots into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    runs = select(quick)
    # the finest runs first, so that two long ones overlap
    runs.sort(key=lambda r: -r.divisions)
    rows = []
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for run, row in zip(runs, pool.map(lambda r: _run(r, out), runs), strict=True):
            nc = row.get("Nc(z/B=1)", np.nan)
            print(f"  {run.label}: {row['status']}, Nc(z/B=1) = {nc:.3f}", flush=True)
            rows.append(row)
    rows.sort(key=lambda r: (list(CONDITIONS).index(r["condition"]), r["formulation"],
                             r["mapping"], r["divisions"]))  # fmt: skip
    write_csv(out / "footing.csv", rows)
    (out / "footing.json").write_text(json.dumps({"quick": quick, "rows": rows}, indent=1))
    (out / "footing.md").write_text(markdown(rows))
    _plots(out, rows)
    return rows


COLUMNS = ("condition", "h", "formulation", "mapping", "status", "Nc(z/B=0.25)",
           "Nc(z/B=0.5)", "Nc(z/B=1)", "largest_drop", "drop_at", "cells", "remeshes",
           "wall_s")  # fmt: skip


def markdown(rows: list[dict]) -> str:
    """The study's table, then Nc(z/B = 1) against h per condition and method."""
    text = ["# Deep strip footing: Nc against mesh size", "",
            "Nc = F / (B Su); `largest_drop`: the largest one-step fall of Nc (fraction) and "
            "the z/B where it ends.  Published at z/B = 1: "
            + ", ".join(f"{k} {v}" for k, v in PUBLISHED.items()) + ".", "",
            markdown_table(rows, COLUMNS), "", "## Nc(z/B = 1) against h", ""]  # fmt: skip
    sizes = sorted({r["divisions"] for r in rows})
    head = "| condition | method | " + " | ".join(f"B/{n}" for n in sizes) + " |"
    text += [head, "|---" * (len(sizes) + 2) + "|"]
    methods = sorted({(r["formulation"], r["mapping"]) for r in rows})
    for condition in CONDITIONS:
        for form, mapping in methods:
            cells = []
            for n in sizes:
                hit = [r for r in rows if r["condition"] == condition and r["divisions"] == n
                       and (r["formulation"], r["mapping"]) == (form, mapping)]  # fmt: skip
                value = hit[0]["Nc(z/B=1)"] if hit else np.nan
                cells.append("-" if not np.isfinite(value) else f"{value:.2f}")
            if any(c != "-" for c in cells):
                text.append(f"| {condition} | {form} {mapping} | " + " | ".join(cells) + " |")
    return "\n".join(text) + "\n"


def _plots(out: Path, rows: list[dict]) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 4.8))
    ax = fig.add_subplot()
    colours = dict(zip(CONDITIONS, ("C0", "C1", "C2", "C3"), strict=True))
    for condition in CONDITIONS:
        for (form, mapping), style in (
            (("u-J", "centroid"), "o-"), (("u-J", "least-squares"), "s--"),
            (("u-p", "centroid"), "^:"),
        ):  # fmt: skip
            sel = sorted((r["divisions"], r["Nc(z/B=1)"]) for r in rows
                         if r["condition"] == condition and r["formulation"] == form
                         and r["mapping"] == mapping)  # fmt: skip
            if sel:
                label = f"{condition}, {form} {mapping}"
                ax.plot([n for n, _ in sel], [v for _, v in sel], style,
                        color=colours[condition], label=label)  # fmt: skip
    for (name, value), ls in zip(PUBLISHED.items(), ("-.", ":"), strict=True):
        ax.axhline(value, color="0.4", lw=0.9, ls=ls, label=f"{name}: {value}")
    sizes = sorted(SIZES)
    ax.set_xscale("log", base=2)
    ax.set_xticks(sizes, [f"B/{n}" for n in sizes])
    ax.set_xlabel("h at the footing edge")
    ax.set_ylabel("Nc = F / (B Su) at z/B = 1")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(out / "footing_convergence.png", dpi=130)

    fig = Figure(figsize=(7, 4.5))
    ax = fig.add_subplot()
    finest = max(r["divisions"] for r in rows)
    for condition in CONDITIONS:
        for r in rows:
            if (r["condition"], r["divisions"], r["formulation"], r["mapping"]) != (
                    condition, finest, "u-J", "centroid"):  # fmt: skip
                continue
            folder = out / "runs" / FootingRun(condition, finest, "u-J", "centroid").folder
            curve = folder / "curve.npy"
            if curve.exists():
                z, nc = np.load(curve).T
                ax.plot(z, nc, label=condition)
    ax.set_xlabel("z / B")
    ax.set_ylabel("Nc = F / (B Su)")
    ax.set_title(f"u-J, centroid mapping, h = B/{finest} at the edge", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "footing_curves.png", dpi=130)
