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
