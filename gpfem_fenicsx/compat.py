"""The one place that knows how dolfinx was installed.

The PyPI wheel ``dolfinx-solver-real`` must be imported (``import dolfinx_solver``) before
``dolfinx`` so that it loads its MPI and PETSc first.  On the official container or a
conda-forge/Spack build that module does not exist and nothing needs doing.  Every module
of the package that needs dolfinx imports this module first.

h5py (the checkpoints) is imported before PETSc: the wheel's PETSc loads its own HDF5 1.14,
the h5py wheel another one, and the second library to load fails ("Not a datatype").
"""

import h5py  # noqa: F401  (before PETSc: see above)

try:  # pragma: no cover - depends on the installation
    import dolfinx_solver  # noqa: F401
except ImportError:  # container, conda-forge or Spack dolfinx
    pass

from mpi4py import MPI
from petsc4py import PETSc

import dolfinx

__all__ = ["MPI", "PETSc", "check_stack", "dolfinx"]


def check_stack() -> None:
    """Print the versions of the numerical stack; raise if a required piece is missing."""
    import basix
    import gmsh
    import numba
    import ufl

    has_mumps = PETSc.Sys.hasExternalPackage("mumps")
    print(
        f"dolfinx {dolfinx.__version__}, basix {basix.__version__}, ufl {ufl.__version__}, "
        f"PETSc {'.'.join(map(str, PETSc.Sys.getVersion()))}, gmsh {gmsh.__version__}, "
        f"numba {numba.__version__}, MPI {MPI.Get_library_version().splitlines()[0].strip()}"
        + ("" if has_mumps else " (no MUMPS)")
    )
