"""The plots by their content: the data drawn is the history's, every axis has its unit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpfem_fenicsx.output.plots import (
    body_force_figure,
    history_figure,
    mesh_field_figure,
    resistance_figure,
)


def rows_of(n=6):
    return [{"step": k + 1, "load_factor": 0.1 * (k + 1), "u_cone_x": 0.0,
             "u_cone_y": -0.02 * (k + 1), "reaction_cone_x": 0.0,
             "reaction_cone_y": 1500.0 * (k + 1), "newton_iterations": 3 + k % 2,
             "remeshed": k % 3 == 2} for k in range(n)]  # fmt: skip


def test_a_history_curve_is_the_history_scaled_with_labelled_axes():
    rows = rows_of()
    fig = history_figure(rows, "load_factor", ["reaction_cone_y"], "load factor",
                         "reaction (kN/m)", scale=1e-3)  # fmt: skip
    ax = fig.axes[0]
    np.testing.assert_allclose(ax.lines[0].get_xydata(),
                               [[r["load_factor"], 1e-3 * r["reaction_cone_y"]] for r in rows])
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("load factor", "reaction (kN/m)")
    assert history_figure(rows, "load_factor", ["missing"], "x", "y") is None


@pytest.mark.parametrize(("axisymmetric", "unit"), [(False, "kN/m"), (True, "kN/rad")])
def test_a_body_force_is_drawn_against_its_travel(axisymmetric, unit):
    """The history labels the components x, y in plane strain and r, z in axisymmetry."""
    rows = rows_of()
    axial = "z" if axisymmetric else "y"
    if axisymmetric:
        rows = [{k.replace("cone_x", "cone_r").replace("cone_y", "cone_z")
                 if k.startswith("reaction_") else k: v for k, v in r.items()} for r in rows]
    ax = body_force_figure(rows, "cone", axisymmetric).axes[0]
    travel = [math.hypot(r["u_cone_x"], r["u_cone_y"]) for r in rows]
    lines = {line.get_label(): line.get_xydata() for line in ax.lines}
    np.testing.assert_allclose(lines[f"F_{axial}"], [[t, 1e-3 * r[f"reaction_cone_{axial}"]]
                                                     for t, r in zip(travel, rows)])  # fmt: skip
    assert ax.get_xlabel() == "cone travel (m)" and ax.get_ylabel().endswith(f"({unit})")
    assert body_force_figure(rows, "footing", axisymmetric) is None


def test_the_resistance_curve_marks_the_remeshes_and_draws_the_band():
    rows = rows_of()
    depth = [r["load_factor"] for r in rows]
    nc = [r["reaction_cone_y"] / 1e3 for r in rows]
    remeshed = [r["remeshed"] for r in rows]
    fig = resistance_figure(depth, nc, remeshed, "footing depth z/B", "Nc = F / (B Su)",
                            band=(0.6, 6.73, 7.16), limits=((2 + math.pi, "Prandtl"),))
    ax = fig.axes[0]
    curve, marks = ax.lines[0], ax.lines[1]
    np.testing.assert_allclose(curve.get_xydata(), np.column_stack([depth, nc]))
    np.testing.assert_allclose(marks.get_xydata(),
                               [[d, v] for d, v, r in zip(depth, nc, remeshed) if r])
    band = ax.containers[0].lines[2][0].get_segments()[0]  # the error bar of the band
    np.testing.assert_allclose(band, [[0.6, 6.73], [0.6, 7.16]])
    prandtl = next(line for line in ax.lines if line.get_label() == "Prandtl")
    assert prandtl.get_ydata()[0] == pytest.approx(2 + math.pi)
    assert "z/B" in ax.get_xlabel() and "Nc" in ax.get_ylabel()


def test_the_deformed_mesh_draws_the_bodies_on_a_robust_colour_scale():
    """Two of 200 cells at 100 times the others do not set the scale: it spans the 2nd to
    the 98th percentile, and the colour bar says that values lie beyond it."""
    rng = np.random.default_rng(0)
    points = rng.random((120, 2))
    cells = np.stack([np.arange(200) % 118, np.arange(200) % 118 + 1,
                      np.arange(200) % 118 + 2], 1)  # fmt: skip
    values = rng.random(200)
    values[[5, 50]] = 100.0
    body = np.array([[0.2, 1.0], [0.4, 1.0], [0.4, 1.3], [0.2, 1.3]])
    fig = mesh_field_figure([(points, cells, values)], "plastic strain", bodies=[body])
    ax = fig.axes[0]
    low, high = ax.collections[0].get_clim()
    assert (low, high) == pytest.approx(tuple(np.percentile(values, [2, 98])))
    assert high < 1.0
    np.testing.assert_allclose(ax.patches[0].get_xy()[:4], body)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    assert fig.axes[1].get_ylabel() == "plastic strain"
