"""Open thin-walled tube sampler pushed into Tresca clay (total stress, axisymmetric PFEM).

The seed's sampler (references.md "Tube sampling"): outer radius 0.0375 m, wall thickness
t = D / (D/t) with D the outer diameter (``parameters.d_over_t`` = 10: t = 7.5 mm, inner
radius 0.030 m, the G-PFEM default; 20: t = 3.75 mm), pushed at 0.0375 m/s (quasi-static, rate
plays no part) to ``penetration`` = 2 D; weightless Tresca soil with Ir = G / Su = 100,
nu = 0.49 (Su = 10 kPa, G = 1 MPa), stress-free at the start.  Formulation ``u-J``.
Variants, all by ``--set parameters.<name>=...`` (the geometry is rebuilt):
  - ``d_over_t`` = 10 | 20;
  - ``taper`` = 0 (round tip: the wall ends in a half circle of diameter t) or 20 (cutting shoe:
    outer face tapered 20 degrees down to the inner edge, rounded with t / 8);
  - ``piston`` = 1: a fixed piston inside the tube, its face at the original surface (gap t/20
    to the wall).
Roughness: smooth by default; rough ``--set contact.bodies.0.friction=adhesion`` with
``contact.bodies.0.adhesion_factor`` = 0.5 (|tau| <= alpha Su, the seed's f = tau - alpha Su).
Domain: r in [0, 0.2] m, z in [0, ``depth``] m (default 0.35; the tube may advance to 0.1 m
above the base), the surface at the top; axis and far side u_r = 0, base fixed;
``in_situ_stress`` (Pa, default 0) starts the soil under an isotropic total stress balanced
by a surcharge that fades out over t below the surface.  Mesh: t/3 in the
column the tube and the sample cross, t/8 in the column the wall cuts (the nodal contact needs
particles finer than the tip's radius: with t/3 the tip slipped between two particles and a
cell bridged it), refined to t/8 where the soil yields; remeshed after every step; 20 steps
per t of advance; the contact set only grows within a solve (``contact.active_set = growing``);
a Newton update is shortened so that no cell falls below 10 % of its area in one update
(``solver.inversion_guard``); the shoe's contact outline is smoothed over t/50
(``contact.bodies.0.smoothing``: its normal turns with a particle round the edge).
The default run (D/t = 10, smooth, round tip) reaches a steady specific recovery ratio from
0.5 D on (2 D in about 20 min serial with the previous remesher; with the current one
1.97 D, and 2 D again with the inversion guard: 540 steps, 92 cut-backs), and so do
D/t = 20 and the rough wall; the 20 degree shoe is steady from 1.75 D (dL/dH 1.27-1.28, run
to 3.33 D); the piston from 3 D (run to 4 D with ``depth`` = 0.65 and to 6 D with 0.8: the
entering soil keeps 0.2 % axial strain, 13-15 % compression ahead of the tip). README,
docs/applications.md.
Outputs: history.csv ``advance`` H (m), ``sample_length`` L (the sample top on the axis above
the tube tip), ``recovery_ratio`` L/H; summary.json ``sampler``: the specific recovery ratio
dL/dH over the last third of the advance and over quarter-D windows, ``steady_from_D``
(from where the windows stay within 0.02 without drifting; NaN: no steady state), the
centreline peaks (compression ahead of the tip, extension inside) of the axial strain
eps_t = 1 / sqrt(1 - 2 e_zz) - 1 from the Almansi strain e = (1 - F^-T F^-1) / 2, and the
strain path method estimate 0.385 t / D (Baligh et al 1987, ring source).  plots/:
``sampler_strain_path.png`` (e_zz, e_rr, e_hoop, e_rz and eps_t on the centreline against
(z - z_tip) / D), ``sampler_recovery.png`` (L/H and dL/dH against H / D, with the window
slopes), ``sampler_contours.png`` (vertical Almansi strain and accumulated plastic shear strain);
``sampler_centreline.csv``.  fields/ has ``almansi_strain`` for ParaView.
Short CI run (``tests/cases/test_sampler.py``): ``--set parameters.penetration=0.015 --set
parameters.mesh_factor=2 --set loading.steps=15``.
"""

import numpy as np

from gpfem_fenicsx.case import (
    Case,
    ContactSpec,
    Dirichlet,
    Loading,
    MeshSpec,
    OutputSpec,
    PointProbe,
    Pressure,
    Rectangle,
    RefineBox,
    RemeshingSpec,
    RigidBodySpec,
    SolverSpec,
)  # fmt: skip
from gpfem_fenicsx.case.errors import CaseError
from gpfem_fenicsx.case.schema import Tresca
from gpfem_fenicsx.contact.shapes import piston as piston_shape
from gpfem_fenicsx.contact.shapes import round_tube, tube

OUTER = 0.0375
D = 2 * OUTER
WIDTH, HEIGHT = 0.2, 0.35
SU, IR, NU = 10.0e3, 100.0, 0.49
#: strain path method, ring source: peak centreline strain about 0.385 t / B (references.md)
SPM_PEAK = 0.385


def wall_thickness(d_over_t: float) -> float:
    """T = D / (D/t), D the outer diameter."""
    return D / d_over_t


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {"geometry": "the tube's position on the soil surface, the mesh boxes and the probes"}


def case(d_over_t: float = 10.0, taper: float = 0.0, piston: float = 0.0,
         penetration: float = 2 * D, mesh_factor: float = 1.0,
         in_situ_stress: float = 0.0, depth: float = HEIGHT) -> Case:  # fmt: skip
    """The sampler; ``mesh_factor`` scales every mesh size (2: the coarse CI mode).

    ``depth``: the soil domain's height (its base is fixed); the tube may advance to 0.1 m
    above the base.
    """
    if not 4 <= d_over_t <= 200:
        raise CaseError("parameters.d_over_t", f"must be in [4, 200], got {d_over_t:g}")
    if not (taper == 0 or 5 <= taper <= 60):
        raise CaseError(
            "parameters.taper", f"must be 0 (round tip) or in [5, 60] deg, got {taper:g}"
        )
    if not HEIGHT <= depth <= 2.0:
        raise CaseError("parameters.depth", f"must be in [{HEIGHT:g}, 2] m, got {depth:g}")
    limit = round(depth - 0.1, 12)  # the deepest tip, 0.1 m above the base (0.25 accepted)
    if penetration <= 0 or penetration > limit:
        raise CaseError("parameters.penetration", f"must be in (0, {limit:g}] m")
    if mesh_factor <= 0:
        raise CaseError("parameters.mesh_factor", "must be > 0")
    if in_situ_stress < 0:
        raise CaseError("parameters.in_situ_stress", "must be >= 0 (compression positive)")
    t = wall_thickness(d_over_t)
    inner = OUTER - t
    length = penetration + 0.1
    if taper > 0:
        parts = tube(inner, t, taper, t / 8, length, depth)
    else:
        parts = round_tube(inner, t, length, depth)
    bodies = [
        RigidBodySpec(
            name="tube",
            parts=parts,
            displacement_y="-penetration * t",
            friction="frictionless",
            adhesion_factor=0.5,
            # the shoe's outline smoothed over t/50: its normal turns with a
            # particle round the edge and the shoulder instead of jumping between faces
            smoothing=t / 50 if taper > 0 else 0.0,
        )
    ]
    if piston:
        bodies.append(RigidBodySpec(name="piston", parts=piston_shape(inner - t / 20, depth, 0.05)))
    h = t / 3 * mesh_factor
    tip_h = t / 8 * mesh_factor
    G = IR * SU
    E = 2 * G * (1 + NU)
    return Case(
        name="sampler",
        description=f"thin-walled tube sampler, D/t = {d_over_t:g}, Tresca Ir = 100 (PFEM, u-J)",
        analysis="axisymmetric",
        formulation="u-J",
        geometry=Rectangle(width=WIDTH, height=depth),
        mesh=MeshSpec(
            generator="gmsh",
            size=0.025 * mesh_factor,
            refine_boxes=(
                RefineBox(0.0, OUTER + 1.6 * t, depth - penetration - 0.5 * D, depth, h, 0.5 * D),
                # the column the wall cuts: the nodal contact needs particles finer than the
                # tip's radius, or the tip slips between two particles and a cell bridges it
                RefineBox(inner - t, OUTER + t, depth - penetration - t, depth, tip_h, 2 * t),
            ),
        ),
        material=Tresca(
            E=E,
            nu=NU,
            Su=SU,
            integration="implicit",
            tolerance=1e-4,
            sigma_v0=in_situ_stress,
            sigma_h0=in_situ_stress,
        ),
        loading=Loading(
            steps=max(10, round(penetration / (0.05 * t))),
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("right", 0, "0"),
                Dirichlet("bottom", 0, "0"),
                Dirichlet("bottom", 1, "0"),
            ),
            # the in-situ stress is balanced by a surcharge on the free surface that fades out
            # over t below it (the particles the tube drags down line its walls)
            pressure=(
                (Pressure("top", "in_situ_stress", fade_level=depth, fade_below=t),)
                if in_situ_stress > 0
                else ()
            ),
        ),
        contact=ContactSpec(bodies=tuple(bodies), penalty=100.0, active_set="growing"),
        # Newton updates that fold a surface particle over its neighbour at the tube's faces
        # are shortened (no cell below 10 % of its area in one update): without it 74 of
        # the default run's 129 failed solves were inverted cells (NaN)
        solver=SolverSpec(max_iterations=15, line_search="l2", atol=2.5e-3, inversion_guard=0.1),
        remeshing=RemeshingSpec(
            enabled=True,
            every=1,
            min_angle=15.0,
            min_size=tip_h,
            contact_size=tip_h,
            wrap_bodies=True,
        ),
        output=OutputSpec(
            fields_every=20,
            point_probes=(PointProbe("sample_top", 0.0, depth),),
            columns={
                "advance": "penetration * load_factor",
                "sample_length": "penetration * load_factor + u_sample_top_z",
                "recovery_ratio": "1 + u_sample_top_z / (penetration * load_factor + 1e-30)",
                "tube_force": "-2 * pi * reaction_tube_z",
            },
            stop_min_angle=3.0,
        ),
        parameters={
            "penetration": penetration,
            "d_over_t": d_over_t,
            "taper": taper,
            "piston": piston,
            "mesh_factor": mesh_factor,
            "thickness": t,
            "in_situ_stress": in_situ_stress,
            "depth": depth,
        },
    )


#: dL/dH is fitted over windows of this advance (in D) for the steady-state check
RECOVERY_WINDOW = 0.25
#: the steady part's window dL/dH stay within this of their mean, and drift less than it
STEADY_TOLERANCE = 0.02
#: and span at least this many windows (0.75 D)
STEADY_WINDOWS = 3


def recovery_windows(H: np.ndarray, L: np.ndarray, width: float) -> np.ndarray:
    """Rows (H_from, H_to, dL/dH): least-squares slopes of L(H) over windows of ``width``.

    The windows tile [0, H_end]; a last window shorter than half the width is dropped, as is
    one with fewer than three samples.
    """
    rows = []
    slack = 1e-9 * width  # a sample on a window's end belongs to both windows
    for k in range(int(np.floor(H[-1] / width + 0.5 + 1e-9))):
        start, end = k * width, min((k + 1) * width, H[-1])
        inside = (H >= start - slack) & (H <= end + slack)
        if inside.sum() >= 3:
            rows.append((start, end, np.polyfit(H[inside], L[inside], 1)[0]))
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def steady_from(windows: np.ndarray, tolerance: float, count: int) -> float:
    """The advance from which dL/dH is steady: the start of the longest tail of windows.

    The tail (at least ``count`` windows) qualifies when every window's dL/dH is within
    ``tolerance`` of the tail's mean and the least-squares line through them changes by
    less than ``tolerance`` over the tail's advance (a drift inside the band is not steady:
    with 0.02 over 0.75 D, a steady tail drifts by less than 0.027 per D).
    NaN when no tail does.
    """
    for first in range(windows.shape[0] - count + 1):
        tail = windows[first:]
        ratio = tail[:, 2]
        if np.max(np.abs(ratio - ratio.mean())) > tolerance:
            continue
        middle = 0.5 * (tail[:, 0] + tail[:, 1])
        drift = np.polyfit(middle, ratio, 1)[0] * (tail[-1, 1] - tail[0, 0])
        if abs(drift) <= tolerance:
            return float(tail[0, 0])
    return float("nan")


def results(case: Case | None, history: list[dict]) -> dict:
    """Recovery ratios L/H and dL/dH, and the advance from which dL/dH is steady.

    L/H at the end; dL/dH over the last third of the advance and over windows of a quarter
    D; ``steady_from_D``: the advance from which the windows' dL/dH stay within 0.02 of
    their mean without drifting, over at least 0.75 D (``steady_from``; NaN: not steady).
    """
    H = np.array([r["advance"] for r in history])
    L = np.array([r["sample_length"] for r in history])
    late = H >= (2.0 / 3.0) * H[-1]
    specific = float(np.polyfit(H[late], L[late], 1)[0]) if late.sum() >= 2 else float("nan")
    windows = recovery_windows(H, L, RECOVERY_WINDOW * D)
    steady = steady_from(windows, STEADY_TOLERANCE, STEADY_WINDOWS)
    return {
        "sampler": {
            "advance": float(H[-1]),
            "advance_over_D": float(H[-1] / D),
            "total_recovery_ratio": float(L[-1] / H[-1]) if H[-1] > 0 else float("nan"),
            "specific_recovery_ratio": specific,
            "specific_recovery_by_advance": [
                {"from_D": a / D, "to_D": b / D, "dL_dH": slope} for a, b, slope in windows
            ],
            "steady_from_D": steady / D,
        }
    }


def centreline(snapshot, tip_y: float) -> dict:
    """Almansi components and eps_t on the axis against the distance above the tube tip / D."""
    from gpfem_fenicsx.output.strain import stretch_strain

    y, e = snapshot.along_axis("almansi_strain")
    return {
        "distance_over_D": (y - tip_y) / D,
        "e_rr": e[:, 0],
        "e_zz": e[:, 1],
        "e_rz": e[:, 2],
        "e_hoop": e[:, 3],
        "eps_t": stretch_strain(e[:, 1]),
    }


def final(case: Case, snapshot, history: list[dict], folder) -> dict:
    """Centreline strain path, contours, recovery curves; peaks against the SPM estimate."""
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    t = case.parameters["thickness"]
    height = case.parameters.get("depth", HEIGHT)
    tip_y = height - history[-1]["advance"]
    path = centreline(snapshot, tip_y)
    header = ",".join(path)
    np.savetxt(folder.parent / "sampler_centreline.csv", np.column_stack(list(path.values())),
               delimiter=",", header=header, comments="")  # fmt: skip
    eps = path["eps_t"]
    # the soil that has passed the tip (inside) and the soil still ahead of it
    inside = path["distance_over_D"] > 0.0
    ahead = ~inside
    peak_compression = float(-eps[ahead].min()) if ahead.any() else 0.0
    peak_extension = float(eps[inside].max()) if inside.any() else 0.0
    # the sample's steady part: a quarter D above the tip to half a D below its top (the
    # centreline values scatter by a few % from cell to cell, so the peak alone overstates)
    top_over_D = history[-1]["sample_length"] / D
    steady = inside & (path["distance_over_D"] > 0.25)
    steady &= path["distance_over_D"] < top_over_D - 0.5
    plateau = float(np.median(eps[steady])) if steady.sum() >= 3 else float("nan")
    spm = SPM_PEAK * t / D

    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    for key in ("e_zz", "e_rr", "e_hoop", "e_rz"):
        ax.plot(path["distance_over_D"], 100 * path[key], label=key)
    ax.plot(path["distance_over_D"], 100 * eps, "k", lw=2, label="eps_t (axial)")
    for sign in (1, -1):
        ax.axhline(100 * sign * spm, color="grey", ls="--", lw=0.8)
    ax.text(ax.get_xlim()[0], 100 * spm, " SPM 0.385 t/D", va="bottom", color="grey")
    ax.set_xlabel("(z - z_tip) / D  (> 0: inside the tube)")
    ax.set_ylabel("centreline strain (%)")
    ax.set_title(_title(case))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "sampler_strain_path.png", dpi=120)

    H = np.array([r["advance"] for r in history])
    L = np.array([r["sample_length"] for r in history])
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    ok = H > 0
    ax.plot(H[ok] / D, L[ok] / H[ok], label="L/H (total)")
    if ok.sum() > 2:
        ax.plot(H[ok][1:] / D, np.diff(L[ok]) / np.diff(H[ok]), lw=0.5, alpha=0.5,
                label="dL/dH (specific, per step)")  # fmt: skip
        windows = recovery_windows(H, L, RECOVERY_WINDOW * D)
        if windows.shape[0]:
            ax.hlines(windows[:, 2], windows[:, 0] / D, windows[:, 1] / D, colors="k", lw=2,
                      label=f"dL/dH over {RECOVERY_WINDOW:g} D")  # fmt: skip
    ax.set_xlabel("advance H / D")
    ax.set_ylabel("recovery ratio")
    ax.set_ylim(0, 2.0)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(_title(case))
    fig.tight_layout()
    fig.savefig(folder / "sampler_recovery.png", dpi=120)

    polys = snapshot.points[snapshot.cells]
    plastic = next((k for k in snapshot.cell if "plastic" in k), None)
    shown = [("vertical Almansi strain e_zz", snapshot.cell["almansi_strain"][:, 1], "RdBu_r")]
    if plastic is not None:
        shown.append((f"{plastic.replace('_', ' ')}", snapshot.cell[plastic], "viridis"))
    fig = Figure(figsize=(5 * len(shown), 6))
    axes = fig.subplots(1, len(shown))
    for ax, (label, values, cmap) in zip(np.atleast_1d(axes), shown):
        # the strain of the sample, not the particles wrapped around the tip (|e| of 1-5)
        clim = (-0.2, 0.2) if cmap == "RdBu_r" else (0, np.percentile(values, 98) or 1.0)
        coll = PolyCollection(polys, array=values, cmap=cmap, clim=clim, edgecolors="none")
        ax.add_collection(coll)
        ax.set_xlim(0, 3 * OUTER)
        ax.set_ylim(tip_y - 1.5 * D, height + 0.5 * D)
        ax.set_aspect("equal")
        fig.colorbar(coll, ax=ax, label=label, shrink=0.8)
        ax.set_xlabel("r (m)")
    np.atleast_1d(axes)[0].set_ylabel("z (m)")
    fig.suptitle(_title(case))
    fig.tight_layout()
    fig.savefig(folder / "sampler_contours.png", dpi=120)
    return {
        "sampler_centreline": {
            "peak_compression_ahead": peak_compression,
            "peak_extension_inside": peak_extension,
            "median_extension_inside": plateau,
            "spm_estimate": spm,
            "points": int(eps.size),
        }
    }


def _title(case: Case) -> str:
    p = case.parameters
    shoe = f"{p['taper']:g} deg taper" if p["taper"] > 0 else "round tip"
    wall = case.contact.bodies[0]
    rough = f"alpha = {wall.adhesion_factor:g}" if wall.friction == "adhesion" else "smooth"
    return (f"sampler D/t = {p['d_over_t']:g}, {shoe}, {rough}"
            + (", piston" if p["piston"] else ""))  # fmt: skip
