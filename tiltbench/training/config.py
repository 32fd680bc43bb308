"""The packaged training defaults (``configs/sb3.yaml``): read, merged, described.

Only the standard library and PyYAML are imported here, so the command line can show the
defaults that ``tiltbench train`` uses in its ``--help`` without loading torch.
"""

from __future__ import annotations

import copy
from functools import lru_cache
from importlib import resources
from typing import Any

import yaml


@lru_cache(maxsize=1)
def _packaged() -> dict[str, Any]:
    text = resources.files("tiltbench.training").joinpath("configs/sb3.yaml").read_text()
    return yaml.safe_load(text)


def packaged_config() -> dict[str, Any]:
    """A copy of the packaged YAML document (``defaults`` and ``envs``)."""
    return copy.deepcopy(_packaged())


def config_algos() -> list[str]:
    """The algorithms the packaged config has settings for."""
    return [k for k in _packaged()["defaults"] if k != "train"]


def merge_config(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` merged in, mapping by mapping (a deep copy; ``over`` wins)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = merge_config(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else copy.deepcopy(v)
    return out


def default_config(env_id: str, algo: str, action_mode: str) -> dict[str, Any]:
    """The packaged defaults for an environment, algorithm and action mode."""
    doc = _packaged()
    algos = config_algos()
    cfg = {"algo": {}, "env_kwargs": {}, "train": dict(doc["defaults"]["train"])}
    cfg = merge_config(cfg, doc["defaults"].get(algo, {}))
    env_part = doc["envs"].get(env_id, {}).get(action_mode, {})
    cfg = merge_config(cfg, {k: v for k, v in env_part.items() if k not in algos})
    cfg = merge_config(cfg, env_part.get(algo, {}))
    return cfg


def describe_default(section: str, key: str, env_ids: list[str],
                     modes: tuple[str, ...] = ("pseudo", "actuator")) -> str:
    """The packaged default of ``section.key`` in words, per algorithm, env and mode.

    E.g. ``describe_default("train", "n_envs", ids)`` gives ``"ppo: 64. sac, td3: 4"``: per
    algorithm the value most cells use, then the cells that differ in brackets. For
    ``--help``, so that the defaults shown are the ones used.
    """
    texts: dict[str, list[str]] = {}
    for algo in config_algos():
        cells: dict[Any, list[str]] = {}
        for env_id in env_ids:
            for mode in modes:
                value = default_config(env_id, algo, mode).get(section, {}).get(key,
                                                                                 "env's own")
                cells.setdefault(value, []).append(f"{env_id.split('/')[-1]} {mode}")
        common = max(cells, key=lambda v: len(cells[v]))
        rest = "; ".join(f"{', '.join(where)}: {v}" for v, where in cells.items()
                         if v != common)
        texts.setdefault(f"{common}" + (f" ({rest})" if rest else ""), []).append(algo)
    return ". ".join(f"{', '.join(algos)}: {text}" for text, algos in texts.items())
