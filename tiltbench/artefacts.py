"""Artefact writes that never lose the previous version: write, fsync, rename.

Every file tiltbench writes for later use (models, run configs, metrics, results,
checkpoint pointers) goes through :func:`atomic_write`: the bytes go to a temporary file in
the same folder, are flushed to disk, and the file is renamed over the target, so a reader
sees either the old or the new file, never a partial one. A model made of several files is
replaced as one unit by :func:`write_file_set`: the files get new names that carry a token,
and the manifest that names them (with every file's SHA-256) is written last; only after it
is in place are the files of the previous version removed.

This module imports nothing from the rest of the package, so every layer may use it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any


def _fsync_dir(folder: Path) -> None:
    """Flush a folder's entry table (the rename) to disk where the OS allows it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _umask_mode() -> int:
    """The mode ``open()`` gives a new file: ``0o666`` less the process umask.

    ``tempfile.mkstemp`` creates its file ``0o600`` (private); an artefact renamed from it
    would stay private, so the temporary file is given this mode before the rename.
    """
    mask = os.umask(0o022)  # reading the umask means setting it; restored at once
    os.umask(mask)
    return 0o666 & ~mask


def _temporary(folder: Path, prefix: str, suffix: str) -> tuple[int, str]:
    """A new temporary file in ``folder`` with the usual umask-derived mode (fd, name)."""
    fd, name = tempfile.mkstemp(dir=folder, prefix=prefix, suffix=suffix)
    try:
        os.chmod(name, _umask_mode())
    except BaseException:
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(name)
        raise
    return fd, name


def atomic_write(path: str | os.PathLike, data: bytes | str) -> Path:
    """Replace ``path`` with ``data`` atomically (temporary file, fsync, rename).

    Args:
        path: Target file; its folder is created.
        data: Bytes, or text (written as UTF-8).

    Returns:
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = _temporary(path.parent, f".{path.name}.", ".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)
    return path


def atomic_write_json(path: str | os.PathLike, obj: Any, **dump_kw: Any) -> Path:
    """:func:`atomic_write` of ``json.dumps(obj, indent=1, **dump_kw)``."""
    return atomic_write(path, json.dumps(obj, indent=1, **dump_kw))


def atomic_write_with(path: str | os.PathLike, writer: Callable[[Path], Any]) -> Path:
    """Atomically produce ``path`` with a writer that needs a file name.

    For ``torch.save``, ``model.save``, ``fig.savefig`` and the like: ``writer(tmp)``
    writes a temporary file in the same folder (with the target's suffix); it is then
    fsynced and renamed over ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = _temporary(path.parent, f".{path.stem}.", path.suffix)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)
    return path


def sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_file_set(manifest: str | os.PathLike, writers: Mapping[str, Callable[[Path], Any]],
                   meta: Mapping[str, Any], token: str) -> Path:
    """Write a model made of several files and its manifest as one unit.

    Each ``writers[key](path)`` writes the file ``<stem>.<token>.<key>`` beside the manifest
    (a writer may add companion files, e.g. ONNX's external data; name them
    ``<path>.data``); then the manifest ``meta`` plus ``"files": {key: {"name", "sha256"}}``
    is written atomically, last. Files of earlier versions (``<stem>.*.<key>`` not named by
    the new manifest) are removed afterwards. A crash at any point leaves a loadable model:
    the old manifest with its old files, or the new one with its new files.

    Args:
        manifest: The ``.json`` manifest path.
        writers: File key (``"npz"``, ``"pt"``, ``"onnx"``) → writer of that file.
        meta: The manifest's other content.
        token: A name part unique to this version (e.g. a content hash prefix).

    Returns:
        The manifest path.
    """
    manifest = Path(manifest)
    folder, stem = manifest.parent, manifest.stem
    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, dict[str, str]] = {}
    for key, writer in writers.items():
        target = folder / f"{stem}.{token}.{key}"
        writer(target)
        for name, p in ((key, target), (f"{key}.data", Path(f"{target}.data"))):
            if p.exists():
                with open(p, "rb+") as f:
                    os.fsync(f.fileno())
                files[name] = {"name": p.name, "sha256": sha256(p)}
    _fsync_dir(folder)
    atomic_write_json(manifest, {**meta, "files": files})
    keep = {entry["name"] for entry in files.values()}
    for key in files:
        for old in folder.glob(f"{stem}.*.{key}"):
            if old.name not in keep:
                with contextlib.suppress(OSError):
                    old.unlink()
    return manifest


def provenance(command: str) -> dict[str, Any]:
    """What a results file records of its run: the command, the time (UTC) and the machine."""
    import platform
    import time

    return {"command": command,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "machine": {"platform": platform.platform(), "python": platform.python_version(),
                        "cpus": os.cpu_count()}}
