"""The CPTu case in its short CI mode: it runs end to end and writes what an engineer reads.

Coarse (h = R/3 at the tip), one cone radius in 8 steps: not a steady state, so only the
outputs, their signs and the excess pore pressure under the face are checked, plus the
undrained strength of the seed's soil against the published range (references.md: about
17-18 kPa) and the cone-factor formulas at that Ir and Delta.
"""

import math

import pytest

from tests.conftest import run_case

SHORT = [
    "parameters.penetration=0.01784", "loading.schedule.0.steps=8",
    "loading.schedule.0.duration=0.892", "mesh.size_near=0.006", "remeshing.min_size=0.006",
    "mesh.refine_boxes.0.size=0.006",
]  # fmt: skip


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
    cpt = result.summary["cpt"]
    assert 16.0e3 < cpt["Su"] < 19.0e3
    ir, delta = cpt["Ir"], cpt["Delta"]
    assert cpt["lu_2004"] == pytest.approx(3.4 + 1.6 * math.log(ir) - 1.9 * delta)
    assert (tmp_path / "plots" / "cpt_profiles.png").exists()
    for name in ("cpt_interface", "cpt_final_profiles"):
        assert (tmp_path / "plots" / f"{name}.png").exists()
    # far below the cone the final p' profile is the initial state: (57.5 + 2 28.9) / 3 kPa
    rows = [line.split(",") for line in (tmp_path / "cpt_final_profiles.csv").read_text()
            .splitlines()[1:]]  # fmt: skip
    deep = [float(v) for name, d, v in rows if name == "p' axis" and float(d) > 30]
    assert deep and max(abs(v - (57.5 + 2 * 28.9) / 3) for v in deep) < 0.2
    interface = result.summary["cpt_interface"]
    assert interface["particles"] > 0 and interface["max_pore_pressure"] > 80.0e3
    assert (tmp_path / "fields" / "solution.pvd").exists()
