"""The one user cache folder of tiltbench: compiled model libraries and numba's kernels.

``$TILTBENCH_CACHE``, else ``~/.cache/tiltbench``. Importing :mod:`tiltbench` points numba's
cache there too (``NUMBA_CACHE_DIR``, ``<cache>/numba/<fingerprint>``) unless it is set
already, so that a non-editable install (whose ``__pycache__`` folders may not be writable)
still caches its kernels, and one folder holds everything to clear or to share between
workers.

The fingerprint is a hash of the package's source files. Numba checks only the stamp of the
file that defines a cached function, not of the functions it calls from other files, so a
kernel cached before an edit of one of its callees would be loaded with the old callee. One
folder per version of the sources rules that out (older folders are left; delete the cache
folder to reclaim them).

This module imports nothing from the rest of the package, so every layer may use it.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def cache_dir() -> Path:
    """Folder for compiled model libraries (and, under ``numba/``, numba's cache), absolute.

    ``$TILTBENCH_CACHE`` where it is set and not empty, else ``~/.cache/tiltbench``.
    """
    folder = os.environ.get("TILTBENCH_CACHE") or Path.home() / ".cache" / "tiltbench"
    return Path(folder).expanduser().absolute()


def source_fingerprint() -> str:
    """16 hex digits of the SHA-256 of every ``.py`` file of the package (names and bytes)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def point_numba_here() -> None:
    """Set ``NUMBA_CACHE_DIR`` to ``<cache>/numba/<fingerprint>`` unless the user set it.

    Numba reads the variable once, at its import; where numba was imported before tiltbench,
    its configuration is set as well (it is read when a kernel is decorated).
    """
    if not os.environ.get("NUMBA_CACHE_DIR"):
        os.environ["NUMBA_CACHE_DIR"] = str(cache_dir() / "numba" / source_fingerprint())
        config = getattr(sys.modules.get("numba"), "config", None)
        if config is not None:
            config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
