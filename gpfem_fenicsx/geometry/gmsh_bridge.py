"""Build a gmsh model on rank 0 and distribute it as a dolfinx mesh."""

from __future__ import annotations

from contextlib import contextmanager

from gpfem_fenicsx.compat import MPI


@contextmanager
def gmsh_session():
    """Gmsh initialised (quiet) for the block, and left as it was found."""
    import gmsh

    initialised = gmsh.isInitialized()
    if not initialised:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        yield gmsh
    finally:
        if not initialised:
            gmsh.finalize()


def gmsh_model_to_mesh(build, comm=MPI.COMM_WORLD):
    """Run ``build(gmsh)`` on rank 0, mesh in 2D with P1 triangles, return the dolfinx mesh.

    ``build`` adds the geometry, one physical surface group and the size options.
    """
    from dolfinx.io import gmsh as gmshio

    with gmsh_session() as gmsh:
        if comm.rank == 0:
            gmsh.model.add("gpfem")
            build(gmsh)
            gmsh.model.mesh.generate(2)
        data = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=2)
        if comm.rank == 0:
            gmsh.model.remove()
    return data.mesh
