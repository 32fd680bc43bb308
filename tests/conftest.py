"""Shared fixtures: random states and actuators inside each vehicle's envelope."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from tiltbench.vehicles import make_vehicle


def random_states(name: str, rng: np.random.Generator, n: int) -> np.ndarray:
    """States spread over the envelope the models are meant for."""
    if name == "pvtol":
        return rng.uniform([-0.6, -1.0, -2, -2], [0.6, 1.0, 2, 2], size=(n, 4))
    x = np.empty((n, 13 if name == "tiltrotor" else 12))
    x[:, 0:3] = rng.uniform(-20, 20, size=(n, 3))
    x[:, 3:6] = rng.uniform(-15, 15, size=(n, 3)) if name != "tiltrotor" else \
        np.column_stack([rng.uniform(0, 35, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)])
    x[:, 6:8] = rng.uniform(-0.6, 0.6, size=(n, 2))
    x[:, 8] = rng.uniform(-np.pi, np.pi, n)
    x[:, 9:12] = rng.uniform(-2, 2, size=(n, 3))
    if name == "tiltrotor":
        x[:, 12] = rng.uniform(np.radians(-10), np.radians(90), n)
    return x


def random_actuators(veh, rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(veh.lower, veh.upper, size=(n, veh.n_u))


@pytest.fixture(params=["pvtol", "quadplane", "tiltrotor", "quadrotor"])
def vehicle(request):
    return make_vehicle(request.param)


def assert_vector_equals_singles(vec, singles, actions) -> None:
    """Step a vector env and its single twins with the same actions; compare every output.

    Singles that finished are reset on the next step (the vector env's next-step autoreset).
    """
    n = len(singles)
    pending = [False] * n
    for acts in actions:
        obs_v, rew_v, term_v, trunc_v, _ = vec.step(acts)
        for i, env in enumerate(singles):
            if pending[i]:
                obs, _ = env.reset()
                rew, term, trunc = 0.0, False, False
            else:
                obs, rew, term, trunc, _ = env.step(acts[i])
            pending[i] = term or trunc
            np.testing.assert_array_equal(obs_v[i], obs)
            assert rew_v[i] == rew and term_v[i] == term and trunc_v[i] == trunc


def load_script(relative: str) -> ModuleType:
    """A script of the repository outside the package (``benchmarks/<name>.py``), as a module."""
    path = Path(__file__).resolve().parents[1] / relative
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
