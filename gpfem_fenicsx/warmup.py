"""``gpfem compile``: compile the material kernels and the default case's forms into the caches.

numba compiles a kernel the first time it runs, and FFCx a form the first time a mesh needs
it; both are cached (``NUMBA_CACHE_DIR``, ``XDG_CACHE_HOME``), so only the first run on a
machine pays for them.  ``make install`` runs this once, so that the first ``make run`` starts
as fast as any later one.  The package's own bytecode is written too: an editable install
has none, and where ``PYTHONDONTWRITEBYTECODE`` is set Python never writes it, so every run
would compile the package's sources again (0.1 s of each start-up on the development
machines).
"""

from __future__ import annotations

import compileall
import tempfile
import time
from pathlib import Path


def compile_all(log=print) -> float:
    """Run every kernel once at a material point, then one step of the default footing."""
    from gpfem_fenicsx.case import load_case
    from gpfem_fenicsx.case.schema import Hencky, Tresca
    from gpfem_fenicsx.material_test import run_material_test
    from gpfem_fenicsx.simulation import run_case

    tic = time.perf_counter()
    write_bytecode()
    specs = [Hencky()] + [Tresca(E=1e5, Su=1e3, integration=integration)
                          for integration in ("explicit", "implex", "implicit")]  # fmt: skip
    for spec in specs:
        label = spec.model + ("" if spec.model == "hencky" else f", {spec.integration}")
        log(f"compiling the material kernel ({label}) ...")
        run_material_test(spec, "simple_shear", [0.05], 2)
    log("compiling the forms of the default case (strip_footing, one step) ...")
    with tempfile.TemporaryDirectory() as folder:
        loaded = load_case("strip_footing", ["loading.steps=1", "parameters.penetration=0.01",
                                             "output.plots=false", "output.fields_every=0"])
        run_case(loaded, Path(folder) / "run")
    return time.perf_counter() - tic


def write_bytecode() -> bool:
    """Byte-compile the package's modules where they are stale.

    False if it could not (a read-only installation: Python then compiles them in memory).
    """
    package = Path(__file__).resolve().parent
    try:
        return bool(compileall.compile_dir(package, quiet=2))
    except OSError:
        return False

