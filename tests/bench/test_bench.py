"""The short versions of ``gpfem bench``: they run end to end and their numbers hang together.

No timing is asserted (benchmarks time; tests check): only that the tables, plots and
document are written and that the errors, orders and splits are consistent.
"""

from __future__ import annotations

import csv
import itertools
import json
import math

import pytest

from tests.conftest import ROOT, gpfem, run_case


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def bench_root(tmp_path_factory):
    """The three quick studies, run once through the CLI into one results folder."""
    root = tmp_path_factory.mktemp("bench")
    for study in ("accuracy", "stability", "scaling"):
        res = gpfem("bench", study, "--quick", "--out", str(root / study), timeout=900)
        assert res.returncode == 0, res.stderr[-2000:]
    return root


def test_accuracy_quick_tables_errors_and_orders(bench_root):
    folder = bench_root / "accuracy"
    for name in ("accuracy.csv", "orders.csv", "accuracy.md", "accuracy_time.png",
                 "accuracy_dofs.png"):  # fmt: skip
        assert (folder / name).exists(), name
    rows = _rows(folder / "accuracy.csv")
    assert all(r["status"] == "completed" for r in rows)
    by = {(r["problem"], r["formulation"], int(r["level"])): r for r in rows}
    # homogeneous problems: exact for P1 (round-off)
    assert float(by["hencky_compression", "u-J", 1]["error"]) < 1e-10
    # the exact Tresca cavity: u-J converges; P1 u is far worse on the coarsest mesh
    cavity = [float(by["cavity_tresca", "u-J", k]["error"]) for k in range(3)]
    assert cavity[0] > cavity[1] > cavity[2]
    assert float(by["cavity_tresca", "u", 0]["error"]) > 10 * cavity[0]
    # Cook's membrane at nu = 0.4999: u locks (error > 50 %), u-J does not
    assert float(by["cook", "u", 1]["error"]) > 0.5 > float(by["cook", "u-J", 1]["error"])
    orders = {(r["problem"], r["formulation"]): r for r in _rows(folder / "orders.csv")}
    assert float(orders["cavity_tresca", "u-J"]["order_h"]) > 1.5
    assert float(orders["terzaghi", "u-J-pw"]["order_h"]) == pytest.approx(1.0, abs=0.2)
    assert orders["hencky_compression", "u"]["order_h"] in ("", "nan")  # round-off: no order
    md = (folder / "accuracy.md").read_text()
    assert "## Observed orders" in md and "| cavity_tresca | u-J |" in md


def test_stability_quick_table_and_recommendation(bench_root):
    folder = bench_root / "stability"
    rows = _rows(folder / "stability.csv")
    groups = {r["group"] for r in rows}
    assert {"incompressibility", "rigidity", "large steps", "penalty", "cam clay",
            "low permeability"} <= groups  # fmt: skip
    by = {(r["scenario"], r["formulation"]): r for r in rows}
    one_step = by["cavity to a/a0 = 2 in 1 step(s)", "u-J"]
    assert one_step["converged"] == "True" and float(one_step["error"]) < 1e-3
    # P1 u shows its checkerboard (indicator near 2), the mixed form a smooth pressure
    cook_u, cook_uj = by["Cook nu = 0.4999", "u"], by["Cook nu = 0.4999", "u-J"]
    assert float(cook_u["oscillation"]) > 1.0 > float(cook_uj["oscillation"])
    data = json.loads((folder / "stability.json").read_text())
    advice = {a["group"]: a for a in data["advice"]}
    assert advice["incompressibility"]["use"] == "u-J"
    assert "## Which formulation to use when" in (folder / "stability.md").read_text()


def test_scaling_quick_split_and_ranks(bench_root):
    folder = bench_root / "scaling"
    rows = _rows(folder / "scaling.csv")
    sweep = [r for r in rows if r["formulation"] == "u-J"]
    assert {int(r["ranks"]) for r in sweep} == {1, 2}
    for r in rows:
        assert r["status"] == "completed", r
        parts = [
            float(r[f"{p}_s"])
            for p in (
                "kernel",
                "assembly",
                "linear_solve",
                "remesh",
                "transfer",
                "rebuild",
                "output",
                "other",
            )
        ]
        assert min(parts) >= 0.0
        # the per-step parts add up to the time per step (max over ranks: at least it)
        assert sum(parts) >= float(r["per_step_s"]) * (1 - 1e-9)
        assert int(r["remeshes"]) >= 1  # the remesh phase ran
    # same mesh on 1 and 2 ranks
    for h in {r["h"] for r in sweep}:
        dofs = {r["dofs"] for r in sweep if r["h"] == h}
        assert len(dofs) == 1
    assert {r["linear_solver"] for r in rows if r["formulation"] == "u"} == {"mumps", "gamg"}
    assert (folder / "scaling.png").exists()


def test_docs_from_the_results(bench_root, tmp_path):
    res = gpfem("bench", "docs", "--out", str(bench_root), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "docs" / "benchmarks.md").read_text()
    for title in ("## Accuracy", "## Stability", "## Scaling", "### Digest",
                  "Which formulation to use when", "Strong scaling"):  # fmt: skip
        assert title in text, title
    assert (tmp_path / "docs" / "benchmarks" / "accuracy_time.png").exists()


def test_bench_bad_input_is_one_line():
    res = gpfem("bench", "accuracy", "--problem", "nope")
    assert res.returncode == 2
    assert res.stderr.startswith("error: --problem: unknown") and res.stderr.count("\n") == 1


def test_timing_split_adds_up(tmp_path):
    """The exclusive phases of a PFEM run sum to its wall time; each ran."""
    result = run_case(
        "strip_footing",
        tmp_path,
        [
            "loading.steps=4",
            "parameters.penetration=0.1",
            "remeshing.every=2",
            "output.plots=false",
        ],
    )
    parts = result.summary["timings"]
    assert sum(parts.values()) == pytest.approx(result.summary["wall_time"], rel=1e-9)
    for name in ("setup", "kernel", "assembly", "linear_solve", "remesh", "rebuild", "output"):
        assert parts[name] > 0.0, name


def test_gamg_preset_matches_mumps(tmp_path):
    """GMRES + GAMG (rigid-body near null space) gives the direct solver's answer on the
    compressible Cook membrane (u), to the Krylov tolerance; mixed forms are refused."""
    tips = {}
    for solver in ("mumps", "gamg"):
        result = run_case("verification/cook", tmp_path / solver,
                          ["formulation=u", "parameters.nu=0.3", "mesh.divisions=32",
                           f"solver.linear_solver={solver}"])  # fmt: skip
        assert result.exit_code == 0
        tips[solver] = result.summary["reference"]["computed"]
    assert tips["gamg"] == pytest.approx(tips["mumps"], rel=1e-6)
    assert math.isfinite(tips["gamg"])
    res = gpfem("validate", "verification/cook", "--set", "solver.linear_solver=gamg")
    assert res.returncode == 2 and "gamg needs formulation = u" in res.stderr


def test_partial_rerun_replaces_only_its_rows(tmp_path):
    """``--problem`` re-runs merge into the previous table (not across quick and full)."""
    from gpfem_fenicsx.bench.report import merge_rerun

    old = [{"problem": p, "level": k} for p in ("a", "b", "c") for k in (0, 1)]
    path = tmp_path / "accuracy.json"
    path.write_text(json.dumps({"quick": False, "seconds": 10.0, "rows": old}))
    new = [{"problem": "b", "level": 0, "redone": True}]
    rows, seconds = merge_rerun(path, new, "problem", ["a", "b", "c"], False, 2.0)
    assert [r["problem"] for r in rows] == ["a", "a", "b", "c", "c"]
    assert rows[2]["redone"] and seconds == 12.0
    assert merge_rerun(path, new, "problem", ["a", "b", "c"], True, 2.0) == (new, 2.0)


def test_peer_ratios_are_quoted_from_their_stored_file(tmp_path):
    """docs/benchmarks.md quotes the stored ratios.sh output verbatim, with its command."""
    from gpfem_fenicsx.bench.docs import PEER_RATIOS, peer_ratios_section

    assert peer_ratios_section(tmp_path) == ""  # no stored run: no section
    stored = tmp_path / PEER_RATIOS
    stored.parent.mkdir(parents=True)
    stored.write_text("# command: bash ratios.sh\n  A/B wall  0.9  1.1  1.3\n")
    section = peer_ratios_section(tmp_path)
    assert "bash ratios.sh" in section and "A/B wall  0.9  1.1  1.3" in section
    repository = (ROOT / "docs" / PEER_RATIOS).read_text().splitlines()
    assert "\n".join(repository[1:]) in (ROOT / "docs" / "benchmarks.md").read_text()


def test_footing_study_reads_nc_and_drops_from_a_run(tmp_path, monkeypatch):
    """One footing run through the study's own runner, shortened to z/B = 0.05: Nc read at
    the depths it reached (nan beyond), the largest one-step drop and the table."""
    from gpfem_fenicsx.bench import footing

    run = footing.FootingRun("prescribed rough", 8, "u-J", "centroid")
    short = [*run.overrides(), "parameters.penetration=0.05", "loading.steps=5"]
    monkeypatch.setattr(footing.FootingRun, "overrides", lambda self: short)
    row = footing._run(run, tmp_path)
    assert row["status"] == "completed" and row["depth_reached"] == pytest.approx(0.05)
    assert all(math.isnan(row[f"Nc(z/B={z:g})"]) for z in footing.DEPTHS)
    history = _rows(tmp_path / "runs" / run.folder / "history.csv")
    nc = [float(r["force"]) / 1e3 for r in history]
    drops = [1 - b / a for a, b in itertools.pairwise(nc)]
    assert row["largest_drop"] == pytest.approx(max(0.0, *drops))
    table = footing.markdown([row])
    assert "| prescribed rough | B/8 | u-J | centroid | completed | - | - | - |" in table
