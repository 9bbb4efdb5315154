"""PFEM particle manager: node cloud, h-adaptivity, gmsh triangulation, history transfer.

Arrays in, arrays out (DESIGN.md section 2): nothing here imports formulations, materials or
output.  ``cloud`` is the only module that touches dolfinx (gather to rank 0, distribute).
"""

import importlib

#: public name -> submodule; loaded on first use (scipy.spatial only when remeshing)
_PUBLIC = {
    "AdaptSettings": "adapt",
    "NodeCloud": "cloud", "distribute_cloud": "cloud", "gather_cloud": "cloud",
    "ParticleManager": "manager", "RemeshError": "manager",
    "RemeshReport": "manager", "RemeshSettings": "manager",
    "KINDS": "transfer", "MAPPINGS": "transfer", "transfer_cell_data": "transfer",
    "GaussField": "state", "NodalField": "state", "ParticleState": "state",
    "Bodies": "bodies",
}  # fmt: skip


def __getattr__(name: str):
    if name in _PUBLIC:
        return getattr(importlib.import_module(f".{_PUBLIC[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "KINDS",
    "MAPPINGS",
    "AdaptSettings",
    "Bodies",
    "GaussField",
    "NodalField",
    "NodeCloud",
    "ParticleManager",
    "ParticleState",
    "RemeshError",
    "RemeshReport",
    "RemeshSettings",
    "distribute_cloud",
    "gather_cloud",
    "transfer_cell_data",
]
