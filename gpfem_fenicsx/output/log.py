"""Logging from rank 0 only, one line per event."""

from __future__ import annotations

import logging
import sys

from gpfem_fenicsx.compat import MPI

LOGGER_NAME = "gpfem"


def setup_logging(verbose: bool = False, comm=MPI.COMM_WORLD) -> logging.Logger:
    """Console logger that prints on rank 0 only (other ranks stay silent)."""
    logger = logging.getLogger(LOGGER_NAME)
    logger.handlers.clear()
    logger.propagate = False
    if comm.rank == 0:
        handler = logging.StreamHandler(sys.stdout)
        handler.setFormatter(logging.Formatter("%(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.DEBUG if verbose else logging.INFO)
    else:
        logger.addHandler(logging.NullHandler())
        logger.setLevel(logging.CRITICAL)
    return logger


def get_logger() -> logging.Logger:
    """The package logger."""
    return logging.getLogger(LOGGER_NAME)


class Progress:
    """The time a run still needs, from its pace since it started (or was resumed).

    remaining = (1 - t) (wall - wall_0) / (t - t_0): the load factor's mean rate so far.
    Cut-backs and remeshes are in that rate; a run that slows down as its mesh grows is
    underestimated, so the figure is a guide, not a promise.
    """

    def __init__(self, t0: float, wall0: float):
        self.t0, self.wall0 = t0, wall0

    def remaining(self, t: float, wall: float) -> float | None:
        """Seconds left at load factor t and wall-clock time ``wall`` (None: no pace yet)."""
        if t <= self.t0 or wall <= self.wall0:
            return None
        return max(0.0, 1.0 - t) * (wall - self.wall0) / (t - self.t0)


def format_duration(seconds: float | None) -> str:
    """'45 s', '12 min', '3 h 05 min' ('?' for None)."""
    if seconds is None:
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    minutes = round(seconds / 60.0)
    if minutes < 60:
        return f"{minutes} min"
    return f"{minutes // 60} h {minutes % 60:02d} min"
