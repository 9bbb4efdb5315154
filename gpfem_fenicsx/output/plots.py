"""PNG plots of the history curves.

Figures are ``matplotlib.figure.Figure`` objects, not pyplot's: no backend is chosen and no
global state is touched, and matplotlib is imported only when a plot is drawn.
"""

from __future__ import annotations

from pathlib import Path


def _subplots(nrows: int = 1, ncols: int = 1, figsize=(6, 4)):
    """A new figure and its axes (pyplot-free)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols)


def _save(fig, path: Path, dpi: int = 120) -> Path:
    """Lay out and write a figure."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def plot_history(
    rows: list[dict], x: str, ys: list[str], path: Path, title: str = ""
) -> Path | None:
    """Plot columns ``ys`` of the history against column ``x``; None if nothing to plot."""
    ys = [y for y in ys if rows and y in rows[0]]
    if not rows or x not in rows[0] or not ys:
        return None
    fig, ax = _subplots(figsize=(6, 4))
    xs = [r[x] for r in rows]
    for y in ys:
        ax.plot(xs, [r[y] for r in rows], marker=".", label=y)
    ax.set_xlabel(x)
    ax.grid(True, alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_material_test(columns: dict, control: str, path: Path, title: str = "",
                       critical_slope: float | None = None) -> Path:  # fmt: skip
    """Four panels of a material-point test: q-eps_q, p'-q, eps_v-ln p', control-p'/q.

    Stresses in kPa (input in Pa), compression positive; the critical-state line q = M p'
    is drawn when ``critical_slope`` is given.
    """
    import numpy as np

    p, q = columns["p"] / 1e3, columns["q"] / 1e3
    fig, axes = _subplots(2, 2, figsize=(9, 7))
    ax = axes[0, 0]
    ax.plot(columns["eps_q"], q, ".-")
    ax.set_xlabel("deviatoric strain eps_q")
    ax.set_ylabel("q (kPa)")
    ax = axes[0, 1]
    ax.plot(p, q, ".-", label="stress path")
    if critical_slope is not None:
        top = max(float(np.max(p)), 1e-12)
        ax.plot([0, top], [0, critical_slope * top], "k--", label=f"q = {critical_slope:g} p'")
        ax.legend()
    ax.set_xlabel("p' (kPa)")
    ax.set_ylabel("q (kPa)")
    ax = axes[1, 0]
    positive = p > 0
    ax.semilogx(p[positive], columns["eps_v"][positive], ".-")
    ax.set_xlabel("p' (kPa, log scale)")
    ax.set_ylabel("volumetric strain eps_v = -ln J")
    ax.invert_yaxis()
    ax = axes[1, 1]
    ax.plot(columns[control], p, ".-", label="p'")
    ax.plot(columns[control], q, ".-", label="q")
    if "pc" in columns:
        ax.plot(columns[control], columns["pc"] / 1e3, ".-", label="pc")
    ax.set_xlabel(control)
    ax.set_ylabel("kPa")
    ax.legend()
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_mesh_field(pieces, label: str, path: Path, title: str = "") -> Path:
    """Deformed mesh with a cell field.

    ``pieces`` is a list of (x (n, 2), cells (m, 3), values (m,)) per rank, as gathered.
    """
    import numpy as np
    from matplotlib.collections import PolyCollection

    polys = np.concatenate([x[c] for x, c, _ in pieces])
    values = np.concatenate([v for _, _, v in pieces])
    fig, ax = _subplots(figsize=(7, 5))
    coll = PolyCollection(polys, array=values, cmap="viridis", edgecolors="k", linewidths=0.1)
    ax.add_collection(coll)
    ax.autoscale()
    ax.set_aspect("equal")
    fig.colorbar(coll, ax=ax, label=label)
    if title:
        ax.set_title(title)
    return _save(fig, path, dpi=130)
