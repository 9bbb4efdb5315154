"""The final state of a run on rank 0: particles, cells, cell and nodal fields, interfaces.

Written to ``final_state.npz`` by every run and handed to a case script's optional
``final(case, snapshot, plots_dir)`` hook (profiles along lines, contour plots, interface
distributions).  Plain numpy arrays: ``numpy.load("final_state.npz")`` reads it back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .strain import axis_profile


@dataclass
class StateSnapshot:
    """Gathered state (ghost particles may appear once per rank; cells are unique).

    Attributes:
        points: (n, 2) current particle positions.
        reference: (n, 2) original positions of the particles.
        cells: (m, 3) triangles (indices into ``points``).
        cell: name -> (m, ...) cell averages (``cauchy_stress`` [xx, yy, xy, hoop],
            ``mean_stress``, ``sqrt_J2``, ``almansi_strain`` [xx, yy, xy, hoop], the
            material's scalar state).
        nodal: name -> (n,) particle values (``pore_pressure`` with a pore-pressure form).
        interfaces: body name -> arrays of its touching particles (``x``, ``y``, ``height``
            above the body's lowest point, ``normal_stress``, ``tangential_stress``,
            ``pore_pressure``).
    """

    points: np.ndarray
    reference: np.ndarray
    cells: np.ndarray
    cell: dict = field(default_factory=dict)
    nodal: dict = field(default_factory=dict)
    interfaces: dict = field(default_factory=dict)
    axisymmetric: bool = False

    @classmethod
    def merge(cls, pieces, axisymmetric: bool = False) -> StateSnapshot:
        """One snapshot from the per-rank (points, reference, cells, cell, nodal, interfaces)."""
        offsets = np.cumsum([0] + [p[0].shape[0] for p in pieces])
        points = np.concatenate([p[0] for p in pieces])
        reference = np.concatenate([p[1] for p in pieces])
        cells = np.concatenate([p[2] + off for p, off in zip(pieces, offsets)]).astype(np.int64)
        cell = {k: np.concatenate([p[3][k] for p in pieces]) for k in pieces[0][3]}
        nodal = {k: np.concatenate([p[4][k] for p in pieces]) for k in pieces[0][4]}
        interfaces = {}
        for body in pieces[0][5]:
            merged = {k: np.concatenate([p[5][body][k] for p in pieces])
                      for k in pieces[0][5][body]}  # fmt: skip
            order = np.argsort(merged["height"])
            interfaces[body] = {k: v[order] for k, v in merged.items()}
        return cls(points, reference, cells, cell, nodal, interfaces, axisymmetric)

    def save(self, path: Path) -> Path:
        """Write ``final_state.npz``.

        Arrays: points, reference, cells, cell:<name>, nodal:<name>, interface:<body>:<name>.
        """
        arrays = {"points": self.points, "reference": self.reference, "cells": self.cells}
        arrays.update({f"cell:{k}": v for k, v in self.cell.items()})
        arrays.update({f"nodal:{k}": v for k, v in self.nodal.items()})
        for body, data in self.interfaces.items():
            arrays.update({f"interface:{body}:{k}": v for k, v in data.items()})
        np.savez_compressed(path, **arrays)
        return Path(path)

    @classmethod
    def load(cls, path: Path, axisymmetric: bool = False) -> StateSnapshot:
        """Read back a ``final_state.npz`` written by :meth:`save`."""
        cell, nodal, interfaces = {}, {}, {}
        with np.load(path) as data:
            for key in data.files:
                kind, _, name = key.partition(":")
                if kind == "cell":
                    cell[name] = data[key]
                elif kind == "nodal":
                    nodal[name] = data[key]
                elif kind == "interface":
                    body, _, name = name.partition(":")
                    interfaces.setdefault(body, {})[name] = data[key]
            return cls(data["points"], data["reference"], data["cells"], cell, nodal,
                       interfaces, axisymmetric)  # fmt: skip

    def _values(self, field_or_values) -> np.ndarray:
        if isinstance(field_or_values, str):
            return np.asarray(self.cell[field_or_values])
        return np.asarray(field_or_values)

    def along_axis(self, name, axis_x: float = 0.0, tolerance: float = 1e-9):
        """(y, values) of cell field ``name`` at the particles on x = axis_x (area-averaged).

        ``name``: a cell field of the snapshot, or an (m, ...) array of cell values.
        """
        return axis_profile(self.points, self.cells, self._values(name), axis_x, tolerance)

    def along_vertical(self, name, x: float, bins: int = 60):
        """(y, values): cell field ``name`` along the vertical line x, binned in height.

        The mean per bin of the cells the line crosses, e.g. a profile beside a shaft.
        """
        xs = self.points[self.cells]
        crossed = (xs[:, :, 0].min(axis=1) <= x) & (xs[:, :, 0].max(axis=1) >= x)
        y = xs[crossed, :, 1].mean(axis=1)
        values = self._values(name)[crossed]
        if y.size == 0:
            return np.zeros(0), np.zeros((0, *values.shape[1:]))
        edges = np.linspace(y.min(), y.max() + 1e-12, bins + 1)
        which = np.clip(np.searchsorted(edges, y, side="right") - 1, 0, bins - 1)
        keep = np.unique(which)
        centres = np.array([y[which == b].mean() for b in keep])
        means = np.array([values[which == b].mean(axis=0) for b in keep])
        return centres, means
