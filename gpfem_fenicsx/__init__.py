"""gpfem-fenicsx: a Particle Finite Element Method platform for geotechnics on FEniCSx."""

__version__ = "0.1.0"
