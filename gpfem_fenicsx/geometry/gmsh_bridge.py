"""Build a gmsh model on rank 0 and distribute it as a dolfinx mesh."""

from __future__ import annotations

from gpfem_fenicsx.compat import MPI


def gmsh_model_to_mesh(build, comm=MPI.COMM_WORLD):
    """Run ``build(gmsh)`` on rank 0, mesh in 2D with P1 triangles, return the dolfinx mesh.

    ``build`` adds the geometry, one physical surface group and the size options.
    """
    import gmsh
    from dolfinx.io import gmsh as gmshio

    initialised = gmsh.isInitialized()
    if not initialised:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        if comm.rank == 0:
            gmsh.model.add("gpfem")
            build(gmsh)
            gmsh.model.mesh.generate(2)
        data = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=2)
        if comm.rank == 0:
            gmsh.model.remove()
    finally:
        if not initialised:
            gmsh.finalize()
    return data.mesh
