"""One numba cache folder per version of the kernel sources.

numba invalidates a cached kernel when its own file changes, not when a function it inlines
from another module does: an edited yield surface kept running inside the cached return
mapping.  ``materials/__init__`` imports this module before any kernel module, because numba
reads its cache folder when a ``cache=True`` function is decorated.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba


def kernel_sources_digest(folder: Path) -> str:
    """SHA-256 (16 hex digits) of the names and contents of the ``*.py`` files in ``folder``."""
    digest = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def key_kernel_cache() -> str:
    """Point numba's cache at ``<NUMBA_CACHE_DIR or XDG cache>/kernels-<digest>``; returns it."""
    base = numba.config.CACHE_DIR or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "gpfem-fenicsx"
    )
    if os.path.basename(base).startswith("kernels-"):  # already keyed (a re-import)
        base = os.path.dirname(base)
    numba.config.CACHE_DIR = os.path.join(
        base, f"kernels-{kernel_sources_digest(Path(__file__).parent)}"
    )
    return numba.config.CACHE_DIR


key_kernel_cache()
