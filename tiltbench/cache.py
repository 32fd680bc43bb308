"""The one user cache folder of tiltbench: compiled model libraries and numba's kernels.

``$TILTBENCH_CACHE``, else ``~/.cache/tiltbench``. Importing :mod:`tiltbench` points numba's
cache there too (``NUMBA_CACHE_DIR``, ``<cache>/numba``) unless it is set already, so that a
non-editable install (whose ``__pycache__`` folders may not be writable) still caches its
kernels, and one folder holds everything to clear or to share between workers.

This module imports nothing from the rest of the package, so every layer may use it.
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """Folder for compiled model libraries (and, under ``numba/``, numba's cache), absolute.

    ``$TILTBENCH_CACHE`` where it is set and not empty, else ``~/.cache/tiltbench``.
    """
    folder = os.environ.get("TILTBENCH_CACHE") or Path.home() / ".cache" / "tiltbench"
    return Path(folder).expanduser().absolute()


def point_numba_here() -> None:
    """Set ``NUMBA_CACHE_DIR`` to ``<cache>/numba`` unless the user set it (before numba loads)."""
    os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_dir() / "numba"))
