"""Tables (CSV + markdown), fitted convergence orders and log-log plots for the studies."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def write_csv(path: Path, rows: list[dict]) -> None:
    """One row per dict; the columns are the union of the keys, in first-seen order."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


def merge_rerun(previous: Path, rows: list[dict], key: str, order: list[str], quick: bool,
                seconds: float) -> tuple[list[dict], float]:  # fmt: skip
    """A partial re-run (some ``key`` values) merged into the study's previous table.

    The rows of the re-run values replace their old rows, the others stay; ``order`` sorts
    by ``key`` (stable within a value).  Nothing is merged across quick and full runs.
    Returns the rows and the seconds of both runs.
    """
    if not previous.exists():
        return rows, seconds
    old = json.loads(previous.read_text())
    if old.get("quick") != quick:
        return rows, seconds
    redone = {r[key] for r in rows}
    kept = [r for r in old["rows"] if r[key] not in redone]
    merged = sorted(kept + rows, key=lambda r: order.index(r[key]))
    return merged, seconds + old.get("seconds", 0.0)


def _cell(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
            return f"{value:.2e}"
        return f"{value:.4g}"
    return str(value)


def markdown_table(rows: list[dict], columns: Sequence[str],
                   headers: Sequence[str] | None = None) -> str:  # fmt: skip
    """A GitHub markdown table of ``columns`` (missing entries shown as ``-``)."""
    headers = list(headers or columns)
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row.get(c, "-")) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def fitted_order(sizes: Sequence[float], errors: Sequence[float]) -> float:
    """Least-squares slope p of log(error) = p log(h) + c over the finite, positive points.

    NaN with fewer than two usable points or when the errors are at round-off (< 1e-10):
    there is no order to observe then.
    """
    h = np.asarray(sizes, float)
    e = np.asarray(errors, float)
    ok = np.isfinite(h) & np.isfinite(e) & (e > 1e-10) & (h > 0)
    if ok.sum() < 2 or np.ptp(np.log(h[ok])) < 1e-12:
        return math.nan
    return float(np.polyfit(np.log(h[ok]), np.log(e[ok]), 1)[0])


def loglog_panels(rows: list[dict], x: str, y: str, path: Path, xlabel: str, ylabel: str,
                  group: str = "problem", series: str = "formulation",
                  titles: dict | None = None) -> None:  # fmt: skip
    """One log-log panel per ``group`` value, one line per ``series`` value."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    groups = list(dict.fromkeys(r[group] for r in rows))
    ncol = min(3, len(groups))
    nrow = math.ceil(len(groups) / ncol)
    fig = Figure(figsize=(4.6 * ncol, 3.6 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax, name in zip(axes.ravel(), groups):
        sel = [r for r in rows if r[group] == name]
        for label in dict.fromkeys(r[series] for r in sel):
            pts = [(r[x], r[y]) for r in sel if r[series] == label]
            pts = [(a, b) for a, b in pts if _positive(a) and _positive(b)]
            if pts:
                xs, ys = zip(*pts)
                ax.loglog(xs, ys, "o-", ms=4, label=label)
        ax.xaxis.set_minor_formatter(NullFormatter())  # no clutter on a narrow log range
        ax.set_title((titles or {}).get(name, name), fontsize=9)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    for ax in axes.ravel()[len(groups) :]:
        ax.set_visible(False)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def _positive(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0
