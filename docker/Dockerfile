# gpfem-fenicsx on the official dolfinx image (real PETSc, MPICH), for clusters.
# Not built on the development machines (no Docker engine there): build it where Docker runs,
#   docker build -f docker/Dockerfile -t gpfem-fenicsx .
# and convert for HPC with e.g. `apptainer build gpfem.sif docker-daemon://gpfem-fenicsx:latest`.
FROM ghcr.io/fenics/dolfinx/dolfinx:v0.11.0

ENV NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg \
    XDG_CACHE_HOME=/tmp/gpfem-cache NUMBA_CACHE_DIR=/tmp/gpfem-cache/numba

WORKDIR /opt/gpfem-fenicsx
COPY pyproject.toml README.md ./
COPY gpfem_fenicsx ./gpfem_fenicsx
COPY cases ./cases
# dolfinx, basix, ufl, ffcx, petsc4py and mpi4py come with the image: install the rest only
# (no `wheel` extra: dolfinx-solver-real is for plain machines).
RUN python3 -m pip install --no-cache-dir "numba>=0.60" "scipy>=1.11" "matplotlib>=3.8" \
        "gmsh>=4.12" "meshio>=5.3" "h5py>=3.10" pytest \
 && python3 -m pip install --no-cache-dir --no-deps -e .
ENV GPFEM_CASES=/opt/gpfem-fenicsx/cases
ENTRYPOINT ["gpfem"]
CMD ["list"]
