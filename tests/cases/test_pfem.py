"""PFEM remeshing in the driver: equilibrium transfer, the deep footing in short mode, MPI."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tests.conftest import gpfem, run_case

HOLD = [  # Prandtl (B/8 at the edge): loaded to t = 0.6, then held; one remesh at step 20
    "mesh.size_near=0.125", "mesh.size=1.0",
    "loading.dirichlet.4.value=-settlement * minimum(t / 0.6, 1.0)",
]  # fmt: skip
FOOTING_SHORT = ["parameters.penetration=0.12", "loading.steps=12", "output.fields_every=1",
                 "output.plots=false"]  # fmt: skip


def test_remesh_of_an_equilibrium_state_keeps_the_reaction(tmp_path):
    """A full re-triangulation at the limit state (every cell mapped, centroid mapping, the
    imbalance released at once) changes the held footing reaction by < 1e-3 (1e-5 measured).
    """
    plain = run_case("verification/prandtl", tmp_path / "a", [*HOLD, "remeshing.enabled=false"])
    remeshed = run_case("verification/prandtl", tmp_path / "b", [
        *HOLD, "remeshing.enabled=true", "remeshing.every=20", "remeshing.local=false",
        "remeshing.relaxation_steps=1", "remeshing.mapping=centroid",
    ])  # fmt: skip
    assert remeshed.summary["remeshes"] == 1
    a = plain.history[-1]["reaction_footing_y"]
    b = remeshed.history[-1]["reaction_footing_y"]
    assert abs(b / a - 1.0) < 1e-3


def _pieces(out):
    """Point counts of the field files of the ParaView series, in time order."""
    series = ET.parse(out / "fields" / "solution.pvd").getroot()
    counts = []
    for ds in series.iter("DataSet"):
        piece = ET.parse(out / "fields" / ds.get("file"))
        sources = [p.get("Source") for p in piece.getroot().iter("Piece")]
        total = 0
        for src in sources:
            vtu = ET.parse(out / "fields" / src).getroot().find(".//Piece")
            total += int(vtu.get("NumberOfPoints"))
        counts.append(total)
    return counts


def test_deep_footing_short_run_remeshes_and_writes_one_series(tmp_path):
    """Twelve steps of the PFEM footing: remeshes happen, particles are added, the fields of
    every mesh epoch are one ParaView time series, the transfer imbalance stays small."""
    result = run_case("strip_footing", tmp_path, FOOTING_SHORT)
    s = result.summary
    assert result.exit_code == 0 and s["status"] == "completed"
    assert s["remeshes"] >= 2
    assert s["nodes"] > s["initial_nodes"]
    assert 0.0 < s["remesh_imbalance_max"] < 5e-3
    rows = result.history
    assert sum(r["remeshed"] for r in rows) == s["remeshes"]
    assert 4.0 < s["bearing_factor"] < 7.0
    counts = _pieces(tmp_path)
    assert len(counts) == len(rows) + 1
    assert len(set(counts)) > 1  # the series holds meshes of different sizes
    assert counts[-1] == s["nodes"]


def test_remeshing_off_never_triangulates(tmp_path, monkeypatch):
    """A case with remeshing off never reaches the particle manager's gmsh call."""
    from gpfem_fenicsx.particles import triangulate

    def fail(*_):
        raise AssertionError("gmsh triangulation called with remeshing off")

    monkeypatch.setattr(triangulate, "_gmsh_triangulate", fail)
    result = run_case("strip_footing", tmp_path, [*FOOTING_SHORT, "remeshing.enabled=false"])
    assert result.exit_code == 0 and result.summary["remeshes"] == 0


@pytest.mark.mpi
@pytest.mark.parametrize("footing", ["contact", "prescribed_smooth"])
def test_remeshing_on_two_ranks_matches_serial(footing, tmp_path):
    """Same remeshes, particle counts and Nc serially and on 2 ranks (the manager decides on
    rank 0 from a rank-independent gathered cloud); with the smooth prescribed base, the
    region that releases particles is evaluated on every rank alike."""
    sets = [a for s in [*FOOTING_SHORT, f"parameters.footing={footing}"] for a in ("--set", s)]
    for np_ in (1, 2):
        res = gpfem("run", "strip_footing", "--out", str(tmp_path / str(np_)), *sets, np=np_)
        assert res.returncode == 0, res.stderr
    s1, s2 = (json.loads((tmp_path / str(k) / "summary.json").read_text()) for k in (1, 2))
    assert s2["ranks"] == 2 and s1["remeshes"] == s2["remeshes"] >= 2
    assert s1["nodes"] == s2["nodes"] and s1["cells"] == s2["cells"]
    assert s1["bearing_factor"] == pytest.approx(s2["bearing_factor"], rel=1e-6)
    n1, n2 = (np.loadtxt(tmp_path / str(k) / "history.csv", delimiter=",", skiprows=1,
                         usecols=[0]) for k in (1, 2))  # fmt: skip
    assert n1.size == n2.size


def test_remesh_of_the_deep_footing_at_a_held_load_keeps_its_reaction(tmp_path):
    """The prescribed rough footing pushed to z/B = 0.3 (B/8, remeshing every 4 steps), then
    held: each remesh during the hold (particles inserted and removed, history mapped, the
    imbalance released over one step) moves the footing's reaction by <= 0.5 % (0.21 % and
    0.41 % measured), and without a remesh the held reaction stays put."""
    result = run_case("strip_footing", tmp_path, [
        "parameters.footing=prescribed", "parameters.penetration=0.3", "loading.steps=40",
        "loading.dirichlet.4.value=-penetration * minimum(t / 0.75, 1.0)",
        "remeshing.relaxation_steps=1", "output.plots=false", "output.fields_every=0",
    ])  # fmt: skip
    assert result.exit_code == 0, result.summary["message"]
    rows = result.history
    held = [k for k, row in enumerate(rows) if row["load_factor"] > 0.75 + 1e-9]
    remeshed = [k for k in held[:-1] if rows[k]["remeshed"]]
    assert len(remeshed) >= 2
    for k in remeshed:
        before, after = rows[k]["force"], rows[k + 1]["force"]
        assert abs(after / before - 1.0) <= 5e-3, (k, before, after)
    quiet = [k for k in held[1:] if not rows[k - 1]["remeshed"] and not rows[k - 2]["remeshed"]]
    for k in quiet:
        assert rows[k]["force"] == pytest.approx(rows[k - 1]["force"], rel=1e-3)
