"""Cone penetration test (CPTu) in saturated Modified Cam clay, axisymmetric PFEM.

The seed's set-up (references.md "CPT", "Seed CPT soil"): standard cone, radius R = 17.84 mm
(10 cm^2), 60 degree apex, pushed at ``velocity`` = 2 cm/s from the soil surface to
``penetration`` (default 10 R); hyperelastic MCC (kappa* = 0.016, lambda* = 0.1, alpha = 23.5,
G0 = 400 kPa, p0 = 10 kPa, pc0 = 70 kPa, M = 1), sigma'_v0 = 57.5 kPa, sigma'_h0 = 28.9 kPa,
pw0 = 80 kPa uniform (weightless soil), k = 1e-7 m/s.  Formulation ``u-J-pw`` (``--set
"formulation=u-pw"`` swaps it).  Smooth interface by default; rough: ``--set
contact.bodies.0.friction=coulomb --set contact.bodies.0.friction_angle=...`` (Coulomb on the
effective normal stress).
Domain: R in [0, 20 R], z in [0, 40 R] (the surface at the top), axis and far side u_r = 0,
base u_z = 0; the total overburden sigma_v0 + pw0 acts as a follower pressure on the surface
that fades out over R below the original surface (the surface particles the cone drags down
line its face and shaft and must not carry it: with it q_c stayed below sigma_v0); the far
side and the base are drained at pw0, the surface is not (its particles end up on the cone's
face and shaft, which are impermeable).  The mesh is R/6 in the column the cone crosses
(``mesh.refine_boxes``), refined to ``min_size`` = R/6 where the soil yields, and remeshed
after every step (or below 15 degrees).  The default run (serial, about 3-5 min) reaches
10 R with a q_c plateau from 4 R; so do the rough cone and ``u-pw`` (README for the numbers).
The cone is one rigid body (shoulder and apex rounded with radius R / 4: soil particles
turning a sharp shoulder inverted cells, and a sharp apex pushes one particle on the axis
ahead of the others) with three zones: the tip below the shoulder (the u2 level of
the sharp cone), the friction sleeve (7.5 R above it) and the shaft.  history.csv: ``depth``
(m, of the tip),
``qc`` = F_tip / (pi R^2), ``qt`` = qc + (1 - a) u2 (net area ratio a = 0.8), ``fs`` = F_sleeve
/ (2 pi R 7.5 R) (Pa), and ``pw_u1|u2|u3`` (mid-face, shoulder, 7.5 R above it; the mean
over the particles touching the cone within R/4, a filter's size: the nearest particle alone
flipped u2 by 100 kPa from step to step) with the contact normal stresses ``sn_*``.
summary.json: ``cpt`` with the steady-state (last 30 % of
the depth) qc, qt, u2, fs, the undrained strength Su of this MCC (undrained triaxial
compression from the initial state, Gauss-point driver), Ir, Delta, N_kt = (qt - sigma_v0)/Su
and the Teh & Houlsby (1991) and Lu et al (2004) cone factors for the same Ir, Delta and
roughness alpha (0 smooth, the adhesion factor, or 1 for Coulomb friction).
Short CI run (``tests/cases/test_cpt.py``): ``--set parameters.penetration=0.01784 --set
loading.schedule.0.steps=8 --set loading.schedule.0.duration=0.892 --set mesh.size_near=0.006
--set remeshing.min_size=0.006 --set mesh.refine_boxes.0.size=0.006``.
"""

import math

import numpy as np

from gpfem_fenicsx.case import (
    Case,
    ContactSpec,
    Dirichlet,
    DrainedBoundary,
    HydraulicsSpec,
    Loading,
    MeshSpec,
    OutputSpec,
    Pressure,
    Rectangle,
    RefineBox,
    RemeshingSpec,
    RigidBodySpec,
    SolverSpec,
    TimeSegment,
    ToolProbe,
)  # fmt: skip
from gpfem_fenicsx.case.schema import CamClay
from gpfem_fenicsx.contact.shapes import cone as cone_shape

R = 0.01784
APEX = 60.0
SHOULDER = R / math.tan(math.radians(APEX / 2))  # shoulder height above the tip
SLEEVE = 7.5 * R
NET_AREA_RATIO = 0.8
SIGMA_V0, SIGMA_H0, PW0 = 57.5e3, 28.9e3, 80.0e3


def _cone_parts(tip_y: float, length: float):
    """The cone and its shaft, one convex part across the axis; shoulder and apex rounded (R/4)."""
    return cone_shape(R, APEX, length, tip_y, shoulder_radius=R / 4, tip_radius=R / 4)


#: keys this case derives other quantities from when it builds the case: --set refuses them
FIXED_KEYS = {
    "geometry": "the cone's position on the soil surface, the mesh boxes and the probe depths",
}


def case(penetration: float = 10 * R, steps: int = 200, velocity: float = 0.02) -> Case:
    """The CPTu case.

    ``steps`` = 200 over 10 R keeps (k / gamma_w) dt / 2 below h^2 / (6 M_c) at h = R/6, so
    FPL stays on at the tip.  With 100 steps it switched itself off, a strip of spurious
    suction formed along the cone face, and the run distorted there at 2.5 R.
    """
    width, height = 20 * R, 40 * R
    cone = RigidBodySpec(
        name="cone",
        parts=_cone_parts(height, penetration + 20 * R),
        displacement_y="-penetration * t",
        friction="frictionless",
        zones=(height + SHOULDER, height + SHOULDER + SLEEVE),
        zone_names=("tip", "sleeve", "shaft"),
    )
    probes = (
        ToolProbe("u1", "cone", 0.5 * R, height + 0.5 * SHOULDER, radius=R / 4),
        ToolProbe("u2", "cone", R, height + SHOULDER, radius=R / 4),
        ToolProbe("u3", "cone", R, height + SHOULDER + SLEEVE, radius=R / 4),
    )
    area = math.pi * R**2
    return Case(
        name="cpt",
        description="CPTu in saturated Modified Cam clay (axisymmetric PFEM, u-J-pw)",
        analysis="axisymmetric",
        formulation="u-J-pw",
        geometry=Rectangle(width=width, height=height),
        # R/6 along the cone's path (3 R wide, 4 R past the final depth): the particle manager
        # refines only where the soil has yielded, so a coarse column ahead of the tip (4 R)
        # reached the cone unrefined and the run stalled at 5 R
        mesh=MeshSpec(
            generator="gmsh",
            size=4 * R,
            size_near=R / 6,
            near_radius=3 * R,
            refine_boxes=(
                RefineBox(0.0, 3 * R, height - penetration - 4 * R, height, R / 6, 3 * R),
            ),
        ),
        material=CamClay(
            kappa_star=0.016,
            lambda_star=0.1,
            alpha=23.5,
            G0=400e3,
            p0=10e3,
            M=1.0,
            sigma_v0=SIGMA_V0,
            sigma_h0=SIGMA_H0,
            pc0=70e3,
            integration="implicit",
        ),
        loading=Loading(
            schedule=(TimeSegment(steps, penetration / velocity),),
            dirichlet=(
                Dirichlet("left", 0, "0"),
                Dirichlet("right", 0, "0"),
                Dirichlet("bottom", 1, "0"),
            ),
            # the overburden acts on the free surface only: it fades out over R below the
            # original surface, so the surface particles the cone drags down do not carry it
            pressure=(Pressure("top", "overburden", fade_level=height, fade_below=R),),
        ),
        hydraulics=HydraulicsSpec(
            permeability=1e-7,
            porosity=0.5,
            initial_pore_pressure="pw0",
            drained=tuple(DrainedBoundary(b, "pw0") for b in ("right", "bottom")),
        ),
        # the contact set only grows within a solve (releases wait for its end): re-detected
        # at every iterate, a particle at the cone's tip chattered in and out and Newton
        # stalled 0.2-0.6 R into the soil; held fixed, free particles sank into the cone
        # during a solve (the run took 4 times longer and gave up at 7.9 R)
        contact=ContactSpec(bodies=(cone,), penalty=100.0, active_set="growing"),
        solver=SolverSpec(max_iterations=15, line_search="bt", atol=5e-6),
        # wrap_bodies: the soil boundary follows the cone (a stretched edge across the tip is
        # split onto its surface) instead of bridging across it with one long cell
        # every step: with every 4 steps the run stalled at 2.9-3.5 R (the cone had moved
        # 0.2 R past the particles on its face); every step it reaches the plateau.
        # wrap_tolerance 0.5: the rounded shoulder is wider than the particles, so a chord
        # across it overlaps the cone by less than half a spacing, which the penalty
        # handles; wrapping such chords (0.1, 0.3) put particles just off the chord and the
        # run stopped on a 3-degree cell at 6.5-6.6 R (at the shoulder with 0.1) instead of
        # reaching 10 R
        remeshing=RemeshingSpec(
            enabled=True,
            every=1,
            min_angle=15.0,
            min_size=R / 6,
            wrap_bodies=True,
            wrap_tolerance=0.5,
        ),
        output=OutputSpec(
            fields_every=10,
            tool_probes=probes,
            columns={
                "depth": "penetration * load_factor",
                "qc": f"-2 * pi * reaction_cone_tip_z / {area}",
                "qt": f"-2 * pi * reaction_cone_tip_z / {area} + {1 - NET_AREA_RATIO} * pw_u2",
                "fs": f"-2 * pi * reaction_cone_sleeve_z / {2 * math.pi * R * SLEEVE}",
            },
            stop_min_angle=3.0,
        ),
        parameters={
            "penetration": penetration,
            "duration": penetration / velocity,
            "overburden": SIGMA_V0 + PW0,
            "pw0": PW0,
        },
    )


def undrained_strength(case: Case) -> dict:
    """Su of this MCC in undrained triaxial compression from the initial state, and Ir.

    Su = q / 2 at 30 % axial strain (the critical state) from the Gauss-point driver; the
    shear modulus of the initial state G = G0 + alpha p0 exp(-eps_v^e / kappa*) (Houlsby).
    """
    from gpfem_fenicsx.material_test import run_material_test
    from gpfem_fenicsx.materials import bind

    spec = case.material
    if spec.model != "cam_clay":  # a total-stress soil (a form swap): its own Su and G
        return {"Su": spec.Su, "G0_initial": spec.shear_modulus,
                "Ir": spec.shear_modulus / spec.Su}  # fmt: skip
    path = run_material_test(spec, "undrained_triaxial", [0.3], 300)
    su = float(path["q"][-1]) / 2.0
    eps = 0.5 * np.log(bind(spec).initial_row[[0, 1, 3]])
    G = spec.G0 + spec.alpha * spec.p0 * math.exp(-eps.sum() / spec.kappa_star)
    return {"Su": su, "G0_initial": G, "Ir": G / su}


def results(case: Case, history: list[dict]) -> dict:
    depth = np.array([r["depth"] for r in history])
    steady = depth >= 0.7 * depth[-1]
    mean = {k: float(np.mean([r[k] for r, s in zip(history, steady) if s]))
            for k in ("qc", "qt", "fs", "pw_u1", "pw_u2", "pw_u3") if k in history[0]}  # fmt: skip
    mean.setdefault("qt", mean["qc"])  # a total-stress form: no pore pressure on the cone
    qc = np.array([r["qc"] for r in history])[steady]
    # the plateau's trend: least-squares slope of q_c against depth, per R, over its mean
    slope = float(np.polyfit(depth[steady] / R, qc, 1)[0]) if qc.size > 2 else 0.0
    drift = slope / max(abs(mean["qc"]), 1e-30)
    strength = undrained_strength(case)
    su, ir = strength["Su"], strength["Ir"]
    sigma_v0_total = case.parameters["overburden"]
    delta = (SIGMA_V0 - SIGMA_H0) / (2 * su)
    # interface roughness alpha = tau_max / Su of the formulas: adhesion gives it directly;
    # Coulomb on sigma'_n (tan(delta) sigma'_n exceeds Su on the face here) counts as fully
    # rough, alpha = 1, on the face and the shaft alike
    body = case.contact.bodies[0]
    alpha = {"frictionless": 0.0, "adhesion": body.adhesion_factor}.get(body.friction, 1.0)
    return {
        "cpt": {
            **{f"steady_{k}": v for k, v in mean.items()},
            "steady_window_depth": [float(depth[steady][0]), float(depth[-1])],
            "steady_qc_slope_per_R": drift,
            **strength,
            "Delta": delta,
            "N_kt": (mean["qt"] - sigma_v0_total) / su,
            "N_c": (mean["qc"] - sigma_v0_total) / su,
            "alpha": alpha,
            "teh_houlsby_1991": (4 / 3) * (1 + math.log(ir)) * (1.25 + ir / 2000)
            - 1.8 * delta
            + 2.4 * alpha
            - 0.2 * alpha,
            "lu_2004": 3.4 + 1.6 * math.log(ir) - 1.9 * delta + 1.3 * alpha,
            "excess_u2_over_su": (mean["pw_u2"] - PW0) / su if "pw_u2" in mean else None,
        }
    }


def plots(case: Case, history: list[dict], folder) -> None:
    """q_c, q_t, f_s and the u1, u2, u3 pore pressures against the tip depth."""
    from matplotlib.figure import Figure

    depth = np.array([r["depth"] for r in history]) / R
    fig = Figure(figsize=(11, 5))
    axes = fig.subplots(1, 3, sharey=True)
    for key, label in (("qc", "q_c"), ("qt", "q_t")):
        if key in history[0]:  # q_t needs the pore pressure u2
            axes[0].plot([r[key] / 1e3 for r in history], depth, label=label)
    axes[0].set_xlabel("cone resistance (kPa)")
    axes[1].plot([r["fs"] / 1e3 for r in history], depth)
    axes[1].set_xlabel("sleeve friction f_s (kPa)")
    for key in ("pw_u1", "pw_u2", "pw_u3"):
        if key in history[0]:  # a pore-pressure formulation
            axes[2].plot([r[key] / 1e3 for r in history], depth, label=key[3:])
    axes[2].axvline(PW0 / 1e3, color="k", lw=0.8, ls="--")
    axes[2].set_xlabel("pore pressure (kPa)")
    axes[0].set_ylabel("tip depth / R")
    axes[0].invert_yaxis()
    for ax in (axes[0], axes[2]):
        if ax.get_legend_handles_labels()[0]:
            ax.legend()
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"CPTu, {case.formulation}, {case.contact.bodies[0].friction} interface")
    fig.tight_layout()
    fig.savefig(folder / "cpt_profiles.png", dpi=120)


def final(case: Case, snapshot, history: list[dict], folder) -> dict:
    """Interface pore pressure and contact stress along the cone; p', pc, sqrt(J2) profiles.

    Interface: the particles touching the cone, against their height above its lowest point
    (in R).  Profiles at the end: on the axis (below the tip) and on the vertical r = 1.5 R
    (beside the shaft), against the depth below the original surface (in R).  p' is the
    mean effective stress, compression positive (the kernel's stress is effective).
    """
    from matplotlib.figure import Figure

    height = case.geometry.height
    contact = snapshot.interfaces.get("cone", {})
    fig = Figure(figsize=(10, 4.5))
    axes = fig.subplots(1, 2, sharey=True)
    if contact and contact["height"].size:
        z = contact["height"] / R
        axes[0].plot(contact["pore_pressure"] / 1e3, z, "o", ms=3, label="pw")
        axes[0].axvline(PW0 / 1e3, color="k", lw=0.8, ls="--")
        axes[1].plot(contact["normal_stress"] / 1e3, z, "o", ms=3, label="sigma_n (total)")
        axes[1].plot(contact["tangential_stress"] / 1e3, z, "s", ms=3, label="tau")
        np.savetxt(folder.parent / "cpt_interface.csv",
                   np.column_stack([contact[k] for k in contact]), delimiter=",",
                   header=",".join(contact), comments="")  # fmt: skip
    for ax in axes:
        ax.axhline(SHOULDER / R, color="grey", lw=0.8)
        ax.axhline((SHOULDER + SLEEVE) / R, color="grey", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
        ax.legend()
    axes[0].set_xlabel("pore pressure on the cone (kPa)")
    axes[1].set_xlabel("contact stress (kPa)")
    axes[0].set_ylabel("height above the tip / R (shoulder, u3 level)")
    fig.suptitle(f"CPTu interface at {history[-1]['depth'] / R:.2f} R")
    fig.tight_layout()
    fig.savefig(folder / "cpt_interface.png", dpi=120)

    quantities = {
        "p' (kPa)": -snapshot.cell["mean_stress"] / 1e3,
        "pc (kPa)": snapshot.cell.get("preconsolidation_pressure", np.zeros(0)) / 1e3,
        "sqrt(J2) (kPa)": snapshot.cell["sqrt_J2"] / 1e3,
    }
    fig = Figure(figsize=(12, 5))
    axes = fig.subplots(1, 3, sharey=True)
    rows = {}
    for ax, (label, values) in zip(axes, quantities.items()):
        if values.size == 0:
            continue
        name = label.split(" ")[0]
        lines = (("axis", snapshot.along_axis(values)),
                 ("r = 1.5 R", snapshot.along_vertical(values, 1.5 * R)))  # fmt: skip
        for where, (y, v) in lines:
            depth = (height - y) / R
            ax.plot(v, depth, label=where)
            rows[f"{name} {where}"] = (depth, v)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
        ax.legend()
    axes[0].set_ylabel("depth below the original surface / R")
    axes[0].set_ylim(0, min(height / R, history[-1]["depth"] / R + 10))
    axes[0].invert_yaxis()
    fig.suptitle(f"profiles at the end (tip at {history[-1]['depth'] / R:.2f} R)")
    fig.tight_layout()
    fig.savefig(folder / "cpt_final_profiles.png", dpi=120)
    with open(folder.parent / "cpt_final_profiles.csv", "w") as out:
        out.write("profile,depth_over_R,value\n")
        for key, (depth, v) in rows.items():
            out.writelines(f"{key},{d:.6g},{x:.6g}\n" for d, x in zip(depth, v))
    touching = contact.get("pore_pressure", np.zeros(0))
    return {
        "cpt_interface": {
            "particles": int(touching.size),
            "max_pore_pressure": (float(np.nanmax(touching)) if np.isfinite(touching).any()
                              else None),
            "max_normal_stress": float(contact["normal_stress"].max()) if touching.size else None,
        }
    }
