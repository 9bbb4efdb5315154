"""gpfem-fenicsx: a Particle Finite Element Method platform for geotechnics on FEniCSx."""

from importlib.metadata import PackageNotFoundError, version

try:  # the one version number is pyproject.toml's, read from the installed metadata
    __version__ = version("gpfem_fenicsx")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "unknown"
