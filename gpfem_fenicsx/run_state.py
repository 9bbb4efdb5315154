"""The driver's state at a converged step, typed: what a checkpoint's ``run.json`` holds.

``RunState.to_json`` is the file's content and ``RunState.from_json`` reads it back, checking
every field's presence and type, so a resume starts from a complete, typed state or refuses
with one line naming the field.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields


@dataclass(frozen=True)
class StepperState:
    """The load stepping (``solver.StepController``): load factor, step size, cut-backs."""

    t: float
    dt: float
    consecutive_cuts: int
    total_cuts: int
    _streak: int


@dataclass(frozen=True)
class ManagerCounters:
    """The particle manager's schedule and quality memory (``particles.ParticleManager``)."""

    count: int
    last_step: int
    last_load_factor: float
    angle_after_last: float
    quality_after_last: float
    seconds: float

    @classmethod
    def of(cls, manager) -> ManagerCounters:
        """The counters of a live manager."""
        return cls(**{f.name: getattr(manager, f.name) for f in fields(cls)})

    def apply(self, manager) -> None:
        """Give a new manager these counters (a resumed run)."""
        for f in fields(self):
            setattr(manager, f.name, getattr(self, f.name))


@dataclass(frozen=True)
class RunState:
    """Everything the driver needs, besides the particles, to go on from a converged step."""

    run_id: str
    step: int
    load_factor: float
    stepping: StepperState
    newton_iterations: int
    solve_time: float
    remeshes: int
    remesh_time: float
    imbalances: tuple[float, ...]
    predictor_dt: float | None
    #: (load factor of the last remesh, duration) of the imbalance release, or None
    relaxation: tuple[float, float] | None
    #: per rigid body, its offset at the step (m)
    body_offsets: tuple[tuple[float, float], ...]
    #: None without remeshing
    particle_manager: ManagerCounters | None
    #: boundary name -> facet tag of the run's geometry
    boundary_ids: dict[str, int]
    #: particles and cells of the first mesh
    initial_nodes: int
    initial_cells: int
    setup_time: float
    wall_time: float = 0.0
    #: particles in the checkpoint's cloud (a check that state.npz and run.json belong together)
    nodes_in_cloud: int | None = None

    def to_json(self) -> dict:
        """Plain JSON values (tuples as lists; no manager: an empty object)."""
        data = _plain(asdict(self))
        data["particle_manager"] = data["particle_manager"] or {}
        return data

    @classmethod
    def from_json(cls, data: dict) -> RunState:
        """Read ``to_json`` output back; ``ValueError`` names the first bad field."""
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
        missing = [f.name for f in fields(cls) if f.name not in data]
        if missing:
            raise ValueError(f"lacks {', '.join(missing)}")
        stepping = data["stepping"]
        stepper = {f.name for f in fields(StepperState)}
        if not isinstance(stepping, dict) or set(stepping) != stepper:
            raise ValueError("stepping: not a load-stepping state")
        manager = data["particle_manager"]
        counters = {f.name for f in fields(ManagerCounters)}
        if not isinstance(manager, dict) or (manager and set(manager) != counters):
            raise ValueError("particle_manager: not the particle manager's counters")
        relaxation = data["relaxation"]
        state = cls(
            run_id=_text(data, "run_id"),
            step=_integer(data, "step"),
            load_factor=_number(data, "load_factor"),
            stepping=StepperState(
                t=_number(stepping, "t"), dt=_number(stepping, "dt"),
                consecutive_cuts=_integer(stepping, "consecutive_cuts"),
                total_cuts=_integer(stepping, "total_cuts"), _streak=_integer(stepping, "_streak"),
            ),
            newton_iterations=_integer(data, "newton_iterations"),
            solve_time=_number(data, "solve_time"),
            remeshes=_integer(data, "remeshes"),
            remesh_time=_number(data, "remesh_time"),
            imbalances=tuple(_numbers(data, "imbalances")),
            predictor_dt=None if data["predictor_dt"] is None else _number(data, "predictor_dt"),
            relaxation=None if relaxation is None else tuple(_numbers(data, "relaxation", 2)),
            body_offsets=tuple(tuple(_numbers({"offset": o}, "offset", 2))
                               for o in _list(data, "body_offsets")),
            particle_manager=ManagerCounters(
                count=_integer(manager, "count"), last_step=_integer(manager, "last_step"),
                **{k: _number(manager, k) for k in counters - {"count", "last_step"}},
            ) if manager else None,
            boundary_ids=_table(data, "boundary_ids"),
            initial_nodes=_integer(data, "initial_nodes"),
            initial_cells=_integer(data, "initial_cells"),
            setup_time=_number(data, "setup_time"),
            wall_time=_number(data, "wall_time"),
            nodes_in_cloud=None if data["nodes_in_cloud"] is None
            else _integer(data, "nodes_in_cloud"),
        )
        return state


def _plain(value):
    """Tuples as lists, recursively: the values ``json.loads`` gives back."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _number(data: dict, key: str) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{key}: expected a finite number, got {value!r}")
    return float(value)


def _integer(data: dict, key: str) -> int:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{key}: expected an integer, got {value!r}")
    return value


def _text(data: dict, key: str) -> str:
    value = data.get(key)
    if not isinstance(value, str) or not value:
        raise ValueError(f"{key}: expected a non-empty string, got {value!r}")
    return value


def _list(data: dict, key: str) -> list:
    value = data.get(key)
    if not isinstance(value, list):
        raise ValueError(f"{key}: expected a list, got {value!r}")
    return value


def _numbers(data: dict, key: str, length: int | None = None) -> list[float]:
    values = _list(data, key)
    if length is not None and len(values) != length:
        raise ValueError(f"{key}: expected {length} numbers, got {values!r}")
    return [_number({key: v}, key) for v in values]


def _table(data: dict, key: str) -> dict[str, int]:
    value = data.get(key)
    if not isinstance(value, dict) or not all(
            isinstance(k, str) and isinstance(v, int) and not isinstance(v, bool)
            for k, v in value.items()):  # fmt: skip
        raise ValueError(f"{key}: expected names with integers, got {value!r}")
    return dict(value)
