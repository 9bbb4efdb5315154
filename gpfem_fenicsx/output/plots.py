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


def history_figure(rows: list[dict], x: str, ys: list[str], xlabel: str, ylabel: str,
                   title: str = "", scale: float = 1.0, labels: dict | None = None):  # fmt: skip
    """Columns ``ys`` of the history against column ``x``, times ``scale``.

    None if there is nothing to plot; ``labels``: legend entries by column.
    """
    ys = [y for y in ys if rows and y in rows[0]]
    if not rows or x not in rows[0] or not ys:
        return None
    fig, ax = _subplots(figsize=(6, 4))
    xs = [r[x] for r in rows]
    for y in ys:
        ax.plot(xs, [scale * r[y] for r in rows], marker=".",
                label=(labels or {}).get(y, y))  # fmt: skip
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    return fig


def plot_history(rows: list[dict], x: str, ys: list[str], path: Path, xlabel: str,
                 ylabel: str, title: str = "", scale: float = 1.0,
                 labels: dict | None = None) -> Path | None:  # fmt: skip
    """Write ``history_figure`` to ``path``; None if there is nothing to plot."""
    fig = history_figure(rows, x, ys, xlabel, ylabel, title, scale, labels)
    return None if fig is None else _save(fig, path)


def force_unit(axisymmetric: bool) -> tuple[float, str]:
    """(scale, unit) of a reaction force: kN per metre (plane strain) or per radian."""
    return 1e-3, "kN/rad" if axisymmetric else "kN/m"


def body_force_figure(rows: list[dict], body: str, axisymmetric: bool, title: str = ""):
    """The force of a rigid body on the soil, each component, against the body's travel."""
    import numpy as np

    ux, uy = f"u_{body}_x", f"u_{body}_y"
    if not rows or ux not in rows[0]:
        return None
    travel = np.hypot([r[ux] for r in rows], [r[uy] for r in rows])
    scale, unit = force_unit(axisymmetric)
    fig, ax = _subplots(figsize=(6, 4))
    for c in ("r", "z") if axisymmetric else ("x", "y"):  # the history's component labels
        key = f"reaction_{body}_{c}"
        if key in rows[0]:
            ax.plot(travel, [scale * r[key] for r in rows], marker=".", label=f"F_{c}")
    if not ax.lines:  # no force columns for this body
        return None
    ax.set_xlabel(f"{body} travel (m)")
    ax.set_ylabel(f"force of the {body} on the soil ({unit})")
    ax.grid(True, alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    return fig


def resistance_figure(depth, resistance, remeshed, xlabel: str, ylabel: str, title: str = "",
                      band=None, limits=()):  # fmt: skip
    """A normalised resistance (Nc = F / (B Su)) against normalised depth (z/B).

    ``remeshed``: (n,) bool, the steps after which the particles were remeshed (marked);
    ``band``: (depth, low, high), a published range drawn as an error bar at that depth;
    ``limits``: (value, label) horizontal reference lines (e.g. Prandtl's 2 + pi).
    """
    import numpy as np

    depth, resistance = np.asarray(depth, float), np.asarray(resistance, float)
    remeshed = np.asarray(remeshed, bool)
    fig, ax = _subplots(figsize=(6, 4))
    ax.plot(depth, resistance, "-", color="C0", label="computed")
    ax.plot(depth[remeshed], resistance[remeshed], "|", color="C1", markersize=8,
            label="remesh")  # fmt: skip
    if band is not None:
        at, low, high = band
        ax.errorbar([at], [0.5 * (low + high)], yerr=[[0.5 * (high - low)]], fmt="none",
                    ecolor="k", capsize=5, label=f"published {low:g}-{high:g}")  # fmt: skip
    for value, label in limits:
        ax.axhline(value, color="0.5", linestyle="--", linewidth=0.8, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    if title:
        ax.set_title(title)
    return fig


def write(fig, path: Path, dpi: int = 120) -> Path | None:
    """Write a figure (None: nothing to plot)."""
    return None if fig is None else _save(fig, path, dpi)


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


def mesh_field_figure(pieces, label: str, title: str = "", bodies=(), percentile=2.0):
    """Deformed mesh with a cell field, and the rigid bodies at their position.

    ``pieces`` is a list of (x (n, 2), cells (m, 3), values (m,)) per rank, as gathered;
    ``bodies`` a list of polygons (k, 2).  The colour scale spans the ``percentile``-th to the
    (100 - ``percentile``)-th percentile of the values, so that a few cells do not saturate it.
    """
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Polygon

    polys = np.concatenate([x[c] for x, c, _ in pieces])
    values = np.concatenate([v for _, _, v in pieces])
    low, high = np.percentile(values, [percentile, 100.0 - percentile]) if values.size else (0, 1)
    if high <= low:
        low, high = float(values.min(initial=0.0)), float(values.max(initial=1.0))
    fig, ax = _subplots(figsize=(7, 5))
    coll = PolyCollection(polys, array=values, cmap="viridis", edgecolors="k", linewidths=0.1)
    coll.set_clim(low, high)
    ax.add_collection(coll)
    for outline in bodies:
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.6", edgecolor="k",
                             linewidth=0.8, zorder=3))  # fmt: skip
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    extend = "both" if values.size and (values.min() < low or values.max() > high) else "neither"
    fig.colorbar(coll, ax=ax, label=label, extend=extend)
    if title:
        ax.set_title(title)
    return fig


def plot_mesh_field(pieces, label: str, path: Path, title: str = "", bodies=()) -> Path:
    """Write ``mesh_field_figure`` to ``path``."""
    return _save(mesh_field_figure(pieces, label, title, bodies), path, dpi=130)
