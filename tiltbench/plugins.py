"""Third-party allocators and vehicles through Python entry points.

A package adds to tiltbench without editing it by declaring entry points in its
``pyproject.toml``::

    [project.entry-points."tiltbench.vehicles"]
    tripvtol = "my_package.tripvtol"        # a module that calls register_profile(...)

    [project.entry-points."tiltbench.allocators"]
    clipped = "my_package.alloc:Clipped"     # an Allocator subclass (or a module that
                                             # registers its classes with @register)

``tiltbench.vehicles`` loads its group when it is imported, ``tiltbench.allocators`` its
own, so a plugin's vehicle has an environment (``tiltbench/<Name>-v0``, from its profile),
benchmark runs and presets, and a plugin's allocator appears in ``available_allocators()``,
``tiltbench bench --allocators`` and the environments' ``allocator=``. A plugin that fails
to load is reported with a warning and skipped; it never stops tiltbench from importing.

This module imports nothing from the rest of the package, so every layer may use it.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

GROUPS = ("tiltbench.vehicles", "tiltbench.allocators")
"""The entry-point groups tiltbench reads."""

LOADED: dict[str, list[str]] = {g: [] for g in GROUPS}
"""Entry points loaded so far, per group (``name = value``)."""


def load_group(group: str, accept: Callable[[Any], None] | None = None) -> list[Any]:
    """Load every entry point of ``group`` once; ``accept(obj)`` handles what each gives.

    Returns:
        The loaded objects.
    """
    if group not in GROUPS:
        raise ValueError(f"group: expected one of {GROUPS}, got {group!r}")
    out = []
    for ep in entry_points(group=group):
        label = f"{ep.name} = {ep.value}"
        if label in LOADED[group]:
            continue
        try:
            obj = ep.load()
            if accept is not None:
                accept(obj)
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not break tiltbench
            warnings.warn(f"tiltbench: plugin {label!r} ({group}) failed to load and is "
                          f"skipped: {type(exc).__name__}: {exc}", stacklevel=2)
            continue
        LOADED[group].append(label)
        out.append(obj)
    return out
