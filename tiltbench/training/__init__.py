"""Learning: teacher-labelled datasets, the distilled neural allocator, SB3 training.

``make_vec_env(env_id, n_envs, seed=…, **env_kwargs)`` gives SB3 training environments over
the batched core; ``load_policy(DIR_OR_NAME)`` a trained agent ready to ``predict``.

The names below are imported on first use, so that ``tiltbench distill`` (torch only, the
``[neural]`` extra) never imports Stable-Baselines3, which the ``[rl]`` extra brings.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {"BatchedVecEnv": "vec_env", "make_vec_env": "vec_env", "LoadedPolicy": "policy",
         "load_policy": "policy", "shipped_policies": "policy"}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)


def __dir__() -> list[str]:
    return __all__
