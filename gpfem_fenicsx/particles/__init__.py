"""PFEM particle manager: node cloud, h-adaptivity, gmsh triangulation, history transfer.

Arrays in, arrays out (DESIGN.md section 2): nothing here imports formulations, materials or
output.  ``cloud`` is the only module that touches dolfinx (gather to rank 0, distribute).
"""

from .adapt import AdaptSettings
from .cloud import NodeCloud, distribute_cloud, gather_cloud
from .manager import INITIAL_SIZE, ParticleManager, RemeshError, RemeshReport, RemeshSettings
from .transfer import KINDS, MAPPINGS, transfer_cell_data

__all__ = [
    "INITIAL_SIZE",
    "KINDS",
    "MAPPINGS",
    "AdaptSettings",
    "NodeCloud",
    "ParticleManager",
    "RemeshError",
    "RemeshReport",
    "RemeshSettings",
    "distribute_cloud",
    "gather_cloud",
    "transfer_cell_data",
]
