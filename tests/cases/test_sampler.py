"""The tube sampler in its short CI mode, and its geometry switches.

Coarse (t/1.5 in the sample column, t/4 where the tip bites) and 0.2 D of advance in 15
steps: not a steady state, so the checks are on the outputs and on what must hold at any
advance: no strain far ahead of the tube, compression on the axis ahead of the tip, a sample
entering the tube (0.5 < L/H < 2), and the Almansi strain of the written state equal to the
one recomputed from the particles' positions.
"""

import numpy as np
import pytest

from gpfem_fenicsx.bench.references import SAMPLER_SHORT
from tests.conftest import assert_headline, gpfem, run_case

SHORT = list(SAMPLER_SHORT)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sampler")
    return out, run_case("sampler", out, SHORT)


def test_sampler_short_run_writes_the_sampling_outputs(short_run):
    out, result = short_run
    assert result.exit_code == 0, result.summary["message"]
    last = result.history[-1]
    assert last["advance"] == pytest.approx(0.015)
    assert last["sample_length"] == pytest.approx(0.015 + last["u_sample_top_z"])
    assert 0.5 < last["recovery_ratio"] < 2.0
    assert_headline("sampler_short", result)
    summary = result.summary
    assert summary["sampler"]["advance_over_D"] == pytest.approx(0.2)
    centre = summary["sampler_centreline"]
    assert centre["peak_compression_ahead"] > 0.0  # the axis ahead of the tip is compressed
    assert centre["spm_estimate"] == pytest.approx(0.385 / 10)
    for name in ("sampler_strain_path", "sampler_recovery", "sampler_contours"):
        assert (out / "plots" / f"{name}.png").exists()


def test_centreline_strain_vanishes_far_ahead_of_the_tube(short_run):
    """Two D and more below the tip the soil has not moved: |eps_t| < 1e-3."""
    out, _ = short_run
    data = np.genfromtxt(out / "sampler_centreline.csv", delimiter=",", names=True)
    assert np.all(np.diff(data["distance_over_D"]) > 0)
    far = data["distance_over_D"] < -2.0
    assert far.sum() >= 3
    assert np.abs(data["eps_t"][far]).max() < 1e-3
    np.testing.assert_allclose(data["eps_t"], 1 / np.sqrt(1 - 2 * data["e_zz"]) - 1, rtol=1e-12)


def test_final_state_holds_the_almansi_strain_of_its_particles(short_run):
    from gpfem_fenicsx.output.strain import almansi_strain

    out, _ = short_run
    state = np.load(out / "final_state.npz")
    e = almansi_strain(state["points"], state["reference"], state["cells"], axisymmetric=True)
    np.testing.assert_allclose(state["cell:almansi_strain"], e, atol=1e-12)
    assert state["interface:tube:normal_stress"].size > 0
    assert np.all(state["interface:tube:normal_stress"] > 0)


def test_geometry_switches_rebuild_the_tube():
    """D/t = 20, a 20 degree shoe and a piston: thinner wall, two bodies; bad values named."""
    from gpfem_fenicsx.case import CaseError, load_case

    case = load_case("sampler", ["parameters.d_over_t=20", "parameters.taper=20",
                                 "parameters.piston=1"]).case  # fmt: skip
    assert case.parameters["thickness"] == pytest.approx(0.075 / 20)
    assert [b.name for b in case.contact.bodies] == ["tube", "piston"]
    wall = np.reshape(case.contact.bodies[0].parts[0], (-1, 2))
    assert wall[:, 0].min() == pytest.approx(0.0375 - 0.00375)
    with pytest.raises(CaseError, match=r"parameters\.d_over_t"):
        load_case("sampler", ["parameters.d_over_t=2"])
    # the deepest advance the domain allows is accepted as written (0.35 - 0.1 rounds below it)
    deepest = load_case("sampler", ["parameters.penetration=0.25"]).case
    assert deepest.parameters["penetration"] == 0.25
    with pytest.raises(CaseError, match=r"parameters\.penetration"):
        load_case("sampler", ["parameters.penetration=0.2500001"])
    # a deeper domain: the soil, the tube, the piston and the sample-top probe move up with
    # the surface, and the advance it allows grows with it
    deep = load_case("sampler", ["parameters.depth=0.65", "parameters.piston=1",
                                 "parameters.penetration=0.5"]).case  # fmt: skip
    assert deep.geometry.height == 0.65 and deep.parameters["depth"] == 0.65
    tube_z = np.reshape(deep.contact.bodies[0].parts[0], (-1, 2))[:, 1]
    assert tube_z.min() == pytest.approx(0.65, abs=1e-3)
    assert deep.output.point_probes[0].y == 0.65
    with pytest.raises(CaseError, match=r"parameters\.depth"):
        load_case("sampler", ["parameters.depth=0.3"])
    proc = gpfem("validate", "sampler", "--set", "parameters.taper=95")
    assert proc.returncode == 2 and "parameters.taper" in proc.stderr
    assert "Traceback" not in proc.stderr


def _deepest_particle_in_the_tube(out, overrides) -> float:
    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.contact.rigid_body import ConvexPart

    case = load_case("sampler", overrides).case
    state = np.load(out / "final_state.npz")
    advance = float(np.genfromtxt(out / "history.csv", delimiter=",", names=True)["advance"][-1])
    tube = case.contact.bodies[0]
    wall = ConvexPart(np.reshape(tube.parts[0], (-1, 2)))
    depth, _ = wall.penetration(state["points"], (0.0, -advance), smoothing=tube.smoothing)
    return float(depth.max())


def test_the_wall_stays_outside_the_soil(short_run):
    """Every particle is outside the tube but for the penalty's micrometres: the round tip
    never passes between two particles.  A tip between two particles leaves them a good part
    of their spacing inside the wall (3 mm once, against a spacing of 1.9 mm at the tip); the
    penalty's compliance p h / (penalty E_ref) is micrometres (13 um at the tip's peak nodal
    pressure): the bound is 1 % of the tip's particle spacing (``remeshing.contact_size``)."""
    from gpfem_fenicsx.case import load_case

    out, result = short_run
    spacing = load_case("sampler", SHORT).case.remeshing.contact_size
    deepest = _deepest_particle_in_the_tube(out, SHORT)
    assert deepest < 0.01 * spacing
    # the run's own record of it, every step (history.csv deepest_in_tube)
    depths = [row["deepest_in_tube"] for row in result.history]
    assert max(depths) < 0.01 * spacing
    assert depths[-1] == pytest.approx(deepest, rel=1e-6, abs=1e-12)


def test_a_cutting_shoe_narrower_than_the_particles_is_wrapped(tmp_path):
    """The 20 degree shoe ends in a t/8 round edge, a quarter of the coarse particle spacing:
    it used to pass between two surface particles at the first contact and cut through the
    soil unseen (cells bridging it, particles 3 mm inside the wall).  The remesher now puts
    particles round the edge (``NodalContact.wrap_paths``): after 0.1 D no particle is deeper
    in the wall than the penalty leaves it."""
    overrides = ["parameters.taper=20", "parameters.penetration=0.0075",
                 "parameters.mesh_factor=2", "loading.steps=10"]  # fmt: skip
    result = run_case("sampler", tmp_path, overrides)
    assert result.exit_code == 0, result.summary["message"]
    assert _deepest_particle_in_the_tube(tmp_path, overrides) < 1e-5
    assert max(row["deepest_in_tube"] for row in result.history) < 1e-5


def test_replot_redoes_the_summary_and_plots_from_the_written_run(short_run, tmp_path):
    """``gpfem replot DIR``: the case script's hooks from case.toml's header, the same
    numbers from history.csv and final_state.npz, the plots written again."""
    import json
    import shutil

    from gpfem_fenicsx.case import load_case

    out, result = short_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "plots")
    loaded = load_case(str(copy / "case.toml"))
    assert loaded.final is not None and loaded.script.name == "sampler.py"
    proc = gpfem("replot", str(copy))
    assert proc.returncode == 0, proc.stderr
    again = json.loads((copy / "summary.json").read_text())
    for key in ("sampler", "sampler_centreline"):
        for name, value in result.summary[key].items():
            if isinstance(value, float) and np.isfinite(value):
                assert again[key][name] == pytest.approx(value, rel=1e-12), (key, name)
    for name in ("sampler_strain_path", "sampler_recovery", "sampler_contours", "force_tube"):
        assert (copy / "plots" / f"{name}.png").exists()
    bad = gpfem("replot", str(tmp_path / "nowhere"))
    assert bad.returncode == 2 and bad.stderr.startswith("error: DIR:")
    assert "Traceback" not in bad.stderr


@pytest.mark.mpi
def test_two_ranks_follow_the_serial_sampler(tmp_path):
    """0.1 D of the coarse round-tip sampler on 1 and 2 ranks.

    Where the two runs took the same steps (same load factors, Newton iterations, cut-backs
    and particle counts after every remesh: at least the first two steps), the tube force
    agrees within 3e-3 (well inside the residual tolerance, 0.37 N/rad against a 4-15 N/rad
    force; measured: 1e-5 on a path shared to the end, 5.3e-4 at the step before two paths
    parted), and L/H at the end within 1e-4 if they shared the whole path (measured: 8e-7).
    Whatever the path, both runs complete and L/H at the end agrees within 2 % (measured:
    0.5 % on another path).

    The step sequence itself is not rank-independent: at the tip Newton stalls near the
    residual tolerance (|R| ~ 0.3-2 N/rad against atol = 0.37 N/rad, the elastic/plastic
    switching of the Gauss points round the tip; the Jacobian is consistent: it matches a
    central difference with h = 1e-9 to 2e-8), so a round-off difference decides whether
    a step converges or is cut.  One of five local 2-rank runs (and one CI run) cut a step
    the serial run did not, and went on through 27 steps instead of 15.
    """
    import json

    sets = ["parameters.penetration=0.0075", "parameters.mesh_factor=2", "loading.steps=10"]
    flags = [a for s in sets for a in ("--set", s)]
    for ranks in (1, 2):
        res = gpfem("run", "sampler", "--out", str(tmp_path / str(ranks)), *flags, np=ranks)
        assert res.returncode == 0, res.stderr
    serial, parallel = (np.genfromtxt(tmp_path / str(k) / "history.csv", delimiter=",",
                                      names=True) for k in (1, 2))  # fmt: skip
    for run in (serial, parallel):
        assert run["load_factor"][-1] == pytest.approx(1.0, abs=1e-12)
    keys = ("load_factor", "newton_iterations", "cutbacks", "nodes", "cells")
    n = min(serial.size, parallel.size)
    same = np.ones(n, dtype=bool)
    for name in keys:
        same &= np.isclose(serial[name][:n], parallel[name][:n], rtol=0.0, atol=1e-12)
    common = n if same.all() else int(np.argmin(same))
    assert common >= 2, f"the runs part at step {common + 1}"
    force = np.abs(serial["reaction_tube_z"][:common])
    difference = np.abs(serial["reaction_tube_z"][:common] - parallel["reaction_tube_z"][:common])
    assert np.all(difference <= 3e-3 * force), difference / force
    s1, s2 = (json.loads((tmp_path / str(k) / "summary.json").read_text()) for k in (1, 2))
    a, b = (s["sampler"]["total_recovery_ratio"] for s in (s1, s2))
    assert b == pytest.approx(a, rel=2e-2)
    if common == serial.size == parallel.size:  # the same path: the same answer
        assert b == pytest.approx(a, rel=1e-4)


def _sampler_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "cases" / "sampler.py"
    spec = importlib.util.spec_from_file_location("sampler_case", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_steady_recovery_is_found_from_where_dL_dH_levels_off():
    """dL/dH over quarter-D windows and the advance it is steady from.

    A sample that enters at dL/dH = 1 up to 1 D and at 1.3 after: steady from 1.0 D, each
    window's slope exact.  One whose dL/dH keeps rising (1 + 0.2 H / D, 0.05 per window):
    no steady state (NaN), and none either for a drift of 0.04 per D: any three windows are
    within 0.01 of their mean, but their line changes by 0.03 over their 0.75 D.
    """
    sampler = _sampler_module()
    D = sampler.D
    H = np.linspace(0.0, 3 * D, 301)
    kinked = np.where(H < D, H, D + 1.3 * (H - D))
    summary = sampler.results(None, [{"advance": h, "sample_length": x} for h, x in
                                     zip(H, kinked)])["sampler"]  # fmt: skip
    assert summary["specific_recovery_ratio"] == pytest.approx(1.3, rel=1e-12)
    windows = summary["specific_recovery_by_advance"]
    assert len(windows) == 12 and windows[-1]["to_D"] == pytest.approx(3.0)
    assert [w["dL_dH"] for w in windows[:4]] == pytest.approx([1.0] * 4, rel=1e-12)
    assert [w["dL_dH"] for w in windows[4:]] == pytest.approx([1.3] * 8, rel=1e-12)
    assert summary["steady_from_D"] == pytest.approx(1.0)
    rising = H + 0.1 * H**2 / D
    summary = sampler.results(None, [{"advance": h, "sample_length": x} for h, x in
                                     zip(H, rising)])["sampler"]  # fmt: skip
    assert summary["specific_recovery_ratio"] == pytest.approx(1.5, rel=1e-9)
    assert summary["specific_recovery_by_advance"][-1]["dL_dH"] == pytest.approx(1.575)
    assert np.isnan(summary["steady_from_D"])
    drifting = H + 0.02 * H**2 / D
    summary = sampler.results(None, [{"advance": h, "sample_length": x} for h, x in
                                     zip(H, drifting)])["sampler"]  # fmt: skip
    last = np.array([w["dL_dH"] for w in summary["specific_recovery_by_advance"][-3:]])
    assert np.abs(last - last.mean()).max() == pytest.approx(0.01)
    assert np.isnan(summary["steady_from_D"])
