"""PNG plots of the history curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def plot_history(
    rows: list[dict], x: str, ys: list[str], path: Path, title: str = ""
) -> Path | None:
    """Plot columns ``ys`` of the history against column ``x``; None if nothing to plot."""
    ys = [y for y in ys if rows and y in rows[0]]
    if not rows or x not in rows[0] or not ys:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    xs = [r[x] for r in rows]
    for y in ys:
        ax.plot(xs, [r[y] for r in rows], marker=".", label=y)
    ax.set_xlabel(x)
    ax.grid(True, alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
