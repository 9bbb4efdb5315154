"""The CPTu case in its short CI mode: it runs end to end and writes what an engineer reads.

Coarse (h = R/3 at the tip), one cone radius in 8 steps: not a steady state, so only the
outputs, their signs and the excess pore pressure under the face are checked, plus the
undrained strength of the seed's soil against the published range (references.md: about
17-18 kPa) and the cone-factor formulas at that Ir and Delta.
"""

import math

import pytest

from gpfem_fenicsx.bench.references import CPT_SHORT
from tests.conftest import assert_headline, run_case

SHORT = list(CPT_SHORT)


def test_cpt_short_run_writes_the_cone_outputs(tmp_path):
    result = run_case("cpt", tmp_path, SHORT)
    assert result.exit_code == 0, result.summary["message"]
    last = result.history[-1]
    for key in ("depth", "qc", "qt", "fs", "pw_u1", "pw_u2", "pw_u3", "sn_u1",
                "reaction_cone_tip_z", "reaction_cone_sleeve_z", "physical_time"):  # fmt: skip
        assert key in last
    assert last["depth"] == pytest.approx(0.01784)
    assert last["physical_time"] == pytest.approx(0.892)
    assert last["qc"] > 0.0 and last["contact_nodes"] > 0
    assert last["pw_u1"] > 80.0e3  # excess pore pressure under the advancing face
    assert_headline("cpt_short", result)
    cpt = result.summary["cpt"]
    assert 16.0e3 < cpt["Su"] < 19.0e3
    ir, delta = cpt["Ir"], cpt["Delta"]
    assert cpt["lu_2004"] == pytest.approx(3.4 + 1.6 * math.log(ir) - 1.9 * delta)
    assert (tmp_path / "plots" / "cpt_profiles.png").exists()
    for name in ("cpt_interface", "cpt_final_profiles", "force_cone"):  # force: r, z columns
        assert (tmp_path / "plots" / f"{name}.png").exists()
    # far below the cone the final p' profile is the initial state: (57.5 + 2 28.9) / 3 kPa
    rows = [line.split(",") for line in (tmp_path / "cpt_final_profiles.csv").read_text()
            .splitlines()[1:]]  # fmt: skip
    deep = [float(v) for name, d, v in rows if name == "p' axis" and float(d) > 30]
    assert deep and max(abs(v - (57.5 + 2 * 28.9) / 3) for v in deep) < 0.2
    interface = result.summary["cpt_interface"]
    assert interface["particles"] > 0 and interface["max_pore_pressure"] > 80.0e3
    # u1 is the mean pw of the particles touching the cone within R/4 of the mid-face point,
    # or (none there: this coarse run's face particles are R/3 apart) the pw of the boundary
    # particle nearest to it
    import numpy as np

    from gpfem_fenicsx.particles.geometry import boundary_edges

    state = np.load(tmp_path / "final_state.npz")
    R, top = 0.01784, 40 * 0.01784
    point = np.array([0.5 * R, top + 0.5 * R / math.tan(math.radians(30)) - 0.01784])
    x, y = state["interface:cone:x"], state["interface:cone:y"]
    near = np.hypot(x - point[0], y - point[1]) <= R / 4
    if near.any():
        expected = state["interface:cone:pore_pressure"][near].mean()
    else:
        surface = np.unique(boundary_edges(state["cells"]))
        distance = np.hypot(*(state["points"][surface] - point).T)
        expected = state["nodal:pore_pressure"][surface[np.argmin(distance)]]
    assert last["pw_u1"] == pytest.approx(expected, rel=1e-9)
    assert (tmp_path / "fields" / "solution.pvd").exists()


@pytest.mark.slow
def test_cpt_full_resolution_reaches_a_plateau_between_the_cone_factor_formulas(tmp_path):
    """The default run (R/6, 200 steps over 10 R; 3-5 min): the full 10 R, q_c flat to 2 % per
    R over the last 30 % of the depth, and N_c = (q_c - sigma_v0)/Su within 10 % of the
    range of Teh & Houlsby (1991) and Lu et al (2004) for the same Ir and Delta (7.45-8.60;
    the run gave 8.19 and a slope of -0.2 % per R)."""
    result = run_case("cpt", tmp_path)
    cpt = result.summary["cpt"]
    assert result.exit_code == 0, result.summary["message"]
    assert result.history[-1]["depth"] == pytest.approx(10 * 0.01784, rel=1e-3)
    assert abs(cpt["steady_qc_slope_per_R"]) < 0.02
    low, high = sorted((cpt["teh_houlsby_1991"], cpt["lu_2004"]))
    assert 0.9 * low < cpt["N_c"] < 1.1 * high


def test_cpt_short_run_two_ranks_match_serial(tmp_path):
    """mpiexec -n 2: q_c, the averaged u1 filter and the gathered interface equal the serial
    run's (rank-independent remeshing, collective probes and snapshot), within 1e3 x the
    residual tolerance (solved to atol 1e-9 here; the case's own is 5e-6)."""
    import json

    from tests.conftest import gpfem

    sets = [arg for s in [*SHORT, "solver.atol=1e-9"] for arg in ("--set", s)]
    for np_, name in ((1, "serial"), (2, "parallel")):
        proc = gpfem("run", "cpt", "--out", str(tmp_path / name), *sets, np=np_)
        assert proc.returncode == 0, proc.stderr[-2000:]
    serial, parallel = (json.loads((tmp_path / n / "summary.json").read_text())
                        for n in ("serial", "parallel"))  # fmt: skip
    for key in ("qc", "pw_u1", "pw_u2", "sn_u1"):
        assert parallel["final"][key] == pytest.approx(serial["final"][key], rel=1e3 * 1e-9)
    assert parallel["cpt_interface"]["particles"] == serial["cpt_interface"]["particles"]
    assert parallel["cells"] == serial["cells"]


def test_a_form_swap_to_a_total_stress_tresca_soil_runs_the_cpt(tmp_path):
    """``--set hydraulics=none`` drops the section, so the CPT runs with u-J and a Tresca
    soil: the cone resistance and the cone factor are computed; the columns that need the pore
    pressure (q_t, u1-u3) are not written, and q_t is q_c in the summary."""
    swap = ["formulation=u-J", "hydraulics=none", "material.model=tresca",
            "material.Su=18e3", "material.E=2e6", "material.nu=0.49"]  # fmt: skip
    result = run_case("cpt", tmp_path, [*SHORT, *swap])
    assert result.exit_code == 0, result.summary["message"]
    last = result.history[-1]
    assert last["qc"] > 0.0 and "qt" not in last and "pw_u2" not in last
    cpt = result.summary["cpt"]
    assert cpt["Su"] == 18e3 and cpt["steady_qt"] == cpt["steady_qc"]
    from gpfem_fenicsx.case import load_case

    overburden = load_case("cpt", [*SHORT, *swap]).case.parameters["overburden"]
    assert cpt["N_c"] == pytest.approx((cpt["steady_qc"] - overburden) / 18e3)
    assert (tmp_path / "plots" / "cpt_profiles.png").is_file()
