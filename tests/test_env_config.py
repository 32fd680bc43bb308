"""An environment's options as one validated dataclass (envs/config.py)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import pytest

import tiltbench  # noqa: F401  (registers the environments)
from tiltbench.envs.config import EnvConfig


def test_options_and_overrides_are_split():
    cfg = EnvConfig.from_options({"action_mode": "actuator", "mass": 1.5, "hold_fraction": 0.5})
    assert cfg.action_mode == "actuator" and cfg.hold_fraction == 0.5
    assert cfg.overrides == {"mass": 1.5}
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.action_mode = "pseudo"  # type: ignore[misc]


def test_the_core_reads_its_config():
    env = gym.make("tiltbench/PVTOL-v0", action_mode="residual", residual_space="actuator",
                   action_repeat=2)
    core = env.unwrapped.core
    assert core.config.flown_mode == core.action_mode == "actuator"
    assert core.mode == "residual" and core.action_repeat == 2
    assert core.config.plant_seed == [0]
    env.close()


@pytest.mark.parametrize(("options", "name"), [
    ({"action_mode": "torque"}, "action_mode"),
    ({"action_mode": "residual", "residual_space": "thrust"}, "residual_space"),
    ({"control_dt": 0.0}, "control_dt"),
    ({"hold_fraction": 1.0}, "hold_fraction"),
    ({"action_repeat": 1.5}, "action_repeat"),
    ({"randomise_actuators": 1.0}, "randomise_actuators"),
    ({"actuator_about_trim": "yes"}, "actuator_about_trim"),
    ({"plant": -1.0}, "plant"),
    ({"plant": 1.0, "plant_seed": -3}, "plant_seed"),
    ({"randomise_plant": 1.0, "wind": {"mean": [1, 0, 0]}}, "randomise_plant"),
])
def test_a_bad_option_is_named_before_any_vehicle_is_built(options, name):
    with pytest.raises(ValueError, match=name):
        EnvConfig.from_options(options)


@pytest.mark.parametrize(("options", "name"), [
    ({"random_limits": [1.0, 2.0, 3.0]}, "random_limits"),
    ({"error_scale": 0.0}, "error_scale"),
    ({"pseudo_scale": [1.0, 2.0, 3.0, 4.0, 5.0]}, "pseudo_scale"),
    ({"observation_noise": (0.1,)}, "observation_noise"),
    ({"scenario": "loop_the_loop"}, "scenario"),
])
def test_a_bad_shape_is_named_once_the_vehicle_is_known(options, name):
    with pytest.raises(ValueError, match=name):
        gym.make("tiltbench/PVTOL-v0", **options)
