"""What the particles carry through a remesh, a checkpoint and a resume.

A :class:`ParticleState` holds every per-particle (n, ...) and per-Gauss-point (m, q, c)
value of a run, each as a named field with its transfer rule:

- nodal fields (:class:`NodalField`) ride on their particles: a kept particle keeps its
  value, a removed one's goes with it, and a particle inserted by a remesh takes the linear
  interpolation of the cell it is inserted in (``adapt``'s interpolation matrix);
- Gauss-point fields (:class:`GaussField`) are kept in the cells a local remesh keeps and
  mapped into the rebuilt ones (``transfer``: centroid or least squares, on the field's kind:
  ``plain``, ``positive`` by its logarithm, ``tensor`` log-Euclidean for b^e).

The manager never looks inside the fields: it maps all nodal arrays by one rule and all
Gauss-point arrays by another (:meth:`ParticleState.map_nodes`, :meth:`map_cells`), so a
field a formulation or material adds travels without a change here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

#: how a Gauss-point field is mapped (``transfer.KINDS``)
GAUSS_KINDS = ("plain", "positive", "tensor")


@dataclass(frozen=True)
class NodalField:
    """A named per-particle field (n, ...)."""

    name: str
    values: np.ndarray


@dataclass(frozen=True)
class GaussField:
    """A named Gauss-point field (m, q, c) and how a remesh maps it (``GAUSS_KINDS``)."""

    name: str
    values: np.ndarray
    kind: str = "plain"

    def __post_init__(self):
        if self.kind not in GAUSS_KINDS:
            raise ValueError(f"kind of {self.name} must be one of {GAUSS_KINDS}, "
                             f"got {self.kind!r}")  # fmt: skip


Array = np.ndarray


@dataclass(frozen=True)
class ParticleState:
    """The particles' and Gauss points' values (local, gathered or checkpointed).

    Attributes:
        reference: (n, 2) reference position X of each particle.
        total_displacement: (n, 2) x - X.
        initial_size: (n,) the particle's initial mesh size (the coarsening target), or None.
        unknowns: per-particle values of the unknowns that are not increments (pressure,
            volume ratio, pore pressure), (n, bs) each.
        last_increment: the last converged step's increment of every unknown (the
            predictor's), empty when there is none.
        contact_slip: per rigid body, the elastic tangential slip of each particle (0 off it).
        imbalance: within a relaxation window, the transfer imbalance still being released,
            per unknown (a checkpoint's; a remesh makes its own).
        material: the material's Gauss-point history (b^e, hardening variables).
        kinematic: the formulation's Gauss-point history (e.g. F_n, J_n).
        plastic_baseline: (m, q) plastic measure at the last remesh (checkpoint only: a remesh
            resets it to the new epoch's measure).
        in_contact: (n,) True where a particle touches a body (a remesh input; not carried).
        refinement_indicator: (m,) plastic indicator per cell (a remesh input; not carried).
    """

    reference: Array
    total_displacement: Array
    initial_size: Array | None = None
    unknowns: tuple[NodalField, ...] = ()
    last_increment: tuple[NodalField, ...] = ()
    contact_slip: tuple[Array, ...] = ()
    imbalance: tuple[NodalField, ...] = ()
    material: tuple[GaussField, ...] = ()
    kinematic: tuple[GaussField, ...] = ()
    plastic_baseline: Array | None = None
    in_contact: Array | None = None
    refinement_indicator: Array | None = None

    # ------------------------------------------------------------------ structure
    @property
    def num_particles(self) -> int:
        """Number of particles."""
        return int(self.reference.shape[0])

    def map_nodes(self, fn: Callable[[Array], Array]) -> ParticleState:
        """The state with ``fn`` applied to every per-particle array (first axis: particles)."""
        return self._map(_NODAL, fn)

    def map_cells(self, fn: Callable[[Array], Array]) -> ParticleState:
        """The state with ``fn`` applied to every per-cell array (first axis: cells)."""
        return self._map(_CELL, fn)

    def _map(self, names: tuple[str, ...], fn) -> ParticleState:
        changes = {}
        for name in names:
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, tuple):
                changes[name] = tuple(_apply(item, fn) for item in value)
            else:
                changes[name] = fn(np.asarray(value))
        return replace(self, **changes)

    def node_arrays(self) -> list[Array]:
        """Every per-particle array, in a fixed order (``with_arrays`` takes them back)."""
        return self._arrays(_NODAL)

    def cell_arrays(self) -> list[Array]:
        """Every per-cell array, in a fixed order (``with_arrays`` takes them back)."""
        return self._arrays(_CELL)

    def _arrays(self, names: tuple[str, ...]) -> list[Array]:
        out = []
        for name in names:
            value = getattr(self, name)
            if isinstance(value, tuple):
                out.extend(item if isinstance(item, np.ndarray) else item.values for item in value)
            elif value is not None:
                out.append(np.asarray(value))
        return out

    def with_arrays(self, nodes: Sequence[Array], cells: Sequence[Array]) -> ParticleState:
        """The same fields holding ``nodes`` and ``cells``.

        In the order of ``node_arrays`` and ``cell_arrays``.
        """
        nodes, cells = iter(nodes), iter(cells)
        return self.map_nodes(lambda _: next(nodes)).map_cells(lambda _: next(cells))

    @staticmethod
    def concatenate(parts: Sequence[ParticleState], node_order: Array,
                    cell_order: Array) -> ParticleState:  # fmt: skip
        """One state of the parts' particles and cells, concatenated and then reordered."""
        node_parts = [p.node_arrays() for p in parts]
        cell_parts = [p.cell_arrays() for p in parts]
        nodes = [np.concatenate([a[k] for a in node_parts])[node_order]
                 for k in range(len(node_parts[0]))]  # fmt: skip
        cells = [np.concatenate([a[k] for a in cell_parts])[cell_order]
                 for k in range(len(cell_parts[0]))]  # fmt: skip
        return parts[0].with_arrays(nodes, cells)

    # ------------------------------------------------------------------ names
    def unknown(self, name: str) -> Array | None:
        """The per-particle values of unknown ``name``, or None."""
        return _find(self.unknowns, name)

    def increment(self, name: str) -> Array | None:
        """The last step's per-particle increment of unknown ``name``, or None."""
        return _find(self.last_increment, name)

    def imbalance_of(self, name: str) -> Array | None:
        """The imbalance still being released in the equations of ``name``, or None."""
        return _find(self.imbalance, name)

    def history(self, group: str, name: str) -> Array:
        """Gauss-point values of ``name`` in ``material`` or ``kinematic`` (KeyError if absent)."""
        value = _find(getattr(self, group), name)
        if value is None:
            raise KeyError(f"no {group} field {name!r} in the particle state")
        return value

    # ------------------------------------------------------------------ files
    def to_npz(self) -> dict[str, Array]:
        """Flat arrays for ``numpy.savez`` (``from_npz`` reads them back)."""
        out = {"reference": self.reference, "total_displacement": self.total_displacement}
        for name in ("initial_size", "plastic_baseline"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        for group in ("unknowns", "last_increment", "imbalance"):
            out.update({f"{group}/{f.name}": f.values for f in getattr(self, group)})
        for k, slip in enumerate(self.contact_slip):
            out[f"contact_slip/{k}"] = slip
        for group in ("material", "kinematic"):
            for f in getattr(self, group):
                out[f"{group}/{f.kind}/{f.name}"] = f.values
        return out

    @classmethod
    def from_npz(cls, arrays: dict[str, Array]) -> ParticleState:
        """The state written by ``to_npz`` (KeyError or ValueError on a foreign file)."""
        arrays = dict(arrays)

        def group(prefix):
            found = [k for k in arrays if k.startswith(prefix + "/")]  # in the file's order
            return [(k[len(prefix) + 1:], arrays.pop(k)) for k in found]

        gauss = {}
        for name in ("material", "kinematic"):
            gauss[name] = tuple(GaussField(key.split("/", 1)[1], v, key.split("/", 1)[0])
                                for key, v in group(name))  # fmt: skip
        slips = sorted(group("contact_slip"), key=lambda item: int(item[0]))
        state = cls(
            reference=arrays.pop("reference"),
            total_displacement=arrays.pop("total_displacement"),
            initial_size=arrays.pop("initial_size", None),
            plastic_baseline=arrays.pop("plastic_baseline", None),
            unknowns=tuple(NodalField(k, v) for k, v in group("unknowns")),
            last_increment=tuple(NodalField(k, v) for k, v in group("last_increment")),
            imbalance=tuple(NodalField(k, v) for k, v in group("imbalance")),
            contact_slip=tuple(v for _, v in slips),
            material=gauss["material"],
            kinematic=gauss["kinematic"],
        )
        if arrays:
            raise ValueError(f"unknown particle field {sorted(arrays)[0]!r}")
        return state


#: the per-particle and the per-cell attributes of a ParticleState
_NODAL = ("reference", "total_displacement", "initial_size", "unknowns", "last_increment",
          "contact_slip", "imbalance", "in_contact")  # fmt: skip
_CELL = ("material", "kinematic", "plastic_baseline", "refinement_indicator")
assert set(_NODAL + _CELL) == {f.name for f in fields(ParticleState)}


def _apply(item, fn):
    if isinstance(item, np.ndarray):
        return fn(item)
    return replace(item, values=fn(np.asarray(item.values)))


def _find(items, name: str) -> Array | None:
    for item in items:
        if item.name == name:
            return item.values
    return None


__all__ = ["GAUSS_KINDS", "GaussField", "NodalField", "ParticleState"]
