"""Weak formulations, registered by the names of their unknowns (``catalogue``).

The classes are loaded on first use: ``catalogue`` alone is enough to validate a case.
"""

from __future__ import annotations

import importlib

from .catalogue import CATALOGUE


def get_formulation(name: str):
    """The formulation class ``name``; KeyError lists the valid names."""
    try:
        entry = CATALOGUE[name]
    except KeyError:
        raise KeyError(f"unknown formulation {name!r}; valid: {', '.join(CATALOGUE)}") from None
    return getattr(importlib.import_module(f".{entry.module}", __name__), entry.cls)


def __getattr__(attr: str):
    if attr == "FORMULATIONS":  # name -> class, every one loaded
        return {name: get_formulation(name) for name in CATALOGUE}
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


__all__ = ["CATALOGUE", "get_formulation"]
