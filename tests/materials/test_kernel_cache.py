"""numba's kernel cache is keyed on the sources of every kernel module.

numba re-compiles a cached function when its own file changes, but not when a function it
inlines from another file does: an edited ``yield_surfaces.py`` kept running inside the
cached ``backward_euler`` kernel.  One cache folder per digest of all the sources avoids it.
"""

from pathlib import Path

import numba

import gpfem_fenicsx.materials
from gpfem_fenicsx.materials._cache import kernel_sources_digest, key_kernel_cache


def test_the_digest_follows_every_kernel_source(tmp_path):
    (tmp_path / "surface.py").write_text("def f(x):\n    return x\n")
    (tmp_path / "update.py").write_text("from .surface import f\n")
    before = kernel_sources_digest(tmp_path)
    (tmp_path / "surface.py").write_text("def f(x):\n    return 2 * x\n")  # not update.py
    assert kernel_sources_digest(tmp_path) != before
    (tmp_path / "surface.py").write_text("def f(x):\n    return x\n")
    assert kernel_sources_digest(tmp_path) == before


def test_the_cache_folder_is_keyed_on_the_installed_sources():
    folder = Path(gpfem_fenicsx.materials.__file__).parent
    expected = f"kernels-{kernel_sources_digest(folder)}"
    assert Path(numba.config.CACHE_DIR).name == expected
    assert Path(key_kernel_cache()).name == expected  # idempotent: no nested folders
    assert Path(numba.config.CACHE_DIR).parent.name != expected
