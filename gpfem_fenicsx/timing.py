"""Wall-time accounting by phase (kernel, assembly, linear solve, remesh, transfer, output).

One process-wide accumulator, reset at the start of each run.  Phases nest (the kernel runs
inside the residual callback, the transfer inside the remesh, output inside set-up): each
phase's time is kept exclusive of the phases opened inside it, so the parts of
:func:`breakdown` add up to the wall time without double counting.
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager

_exclusive: defaultdict[str, float] = defaultdict(float)
_stack: list[list] = []  # [phase, start, time spent in nested phases]


def reset() -> None:
    """Forget every total (the start of a run)."""
    _exclusive.clear()
    _stack.clear()


def begin(phase: str) -> None:
    """Open ``phase`` (closed by :func:`end`)."""
    _stack.append([phase, time.perf_counter(), 0.0])


def end() -> float:
    """Close the innermost phase; returns its inclusive seconds."""
    phase, start, nested = _stack.pop()
    inclusive = time.perf_counter() - start
    _exclusive[phase] += inclusive - nested
    if _stack:
        _stack[-1][2] += inclusive
    return inclusive


@contextmanager
def timed(phase: str):
    """Add the wall time of the ``with`` body (or decorated call) to ``phase``."""
    begin(phase)
    try:
        yield
    finally:
        end()


def totals() -> dict[str, float]:
    """Exclusive seconds per raw phase name."""
    return dict(_exclusive)


#: reported part -> the raw phases it sums
PARTS = {
    "setup": ("setup", "jit"),
    "kernel": ("kernel",),
    "assembly": ("residual_callback", "jacobian_callback"),
    "linear_solve": ("snes",),
    "remesh": ("particle_manager",),
    "transfer": ("transfer",),
    "rebuild": ("remesh_epoch",),
    "output": ("output",),
}


def breakdown(wall: float) -> dict[str, float]:
    """Exclusive seconds per part of a run that took ``wall`` s.

    setup: mesh, spaces, forms, the initial state and the first kernel call of the process
    (numba code loaded from its cache); kernel: the material update at the Gauss points,
    wherever it runs; assembly: residual and Jacobian callbacks without the
    kernel (contact terms included); linear_solve: SNES without its callbacks (the MUMPS
    factorisation and solve, line-search bookkeeping); remesh: the particle manager without
    the transfer; transfer: the Gauss-point history mapping; rebuild: the rest of a remesh
    (gather, distribution, spaces, forms bound from the cache, fields); output: fields, probes,
    reactions and history; other: the step loop's own bookkeeping.
    """
    parts = {name: sum(_exclusive.get(raw, 0.0) for raw in raws) for name, raws in PARTS.items()}
    parts["other"] = max(wall - sum(parts.values()), 0.0)
    return parts
