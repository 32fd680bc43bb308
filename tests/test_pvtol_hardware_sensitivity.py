"""benchmarks/pvtol_hardware_sensitivity.py: each effect reaches the plant, and only it."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

_SPEC = importlib.util.spec_from_file_location(
    "pvtol_hardware_sensitivity",
    Path(__file__).parents[1] / "benchmarks" / "pvtol_hardware_sensitivity.py")
hw = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(hw)


def test_the_bench_without_an_effect_is_the_model_with_its_friction():
    plant = hw.plant_with(None, 0.0)
    p = plant.vehicle.params
    assert p.friction_pitch == p.friction_yaw == hw.FRICTION
    assert plant.sensor_delay == 0 and not np.any(plant.sensor_noise)
    assert not np.any(plant.backlash) and not np.any(plant.servo_offset)


@pytest.mark.parametrize("effect", sorted(hw.EFFECTS))
def test_each_effect_changes_its_own_part_of_the_plant(effect):
    size = hw.EFFECTS[effect][1][-2]
    base, plant = hw.plant_with(None, 0.0), hw.plant_with(effect, size)
    bp, pp = base.vehicle.params, plant.vehicle.params
    moved = {
        "backlash": np.any(plant.backlash[[1, 3]] > 0) and not np.any(plant.backlash[[0, 2]]),
        "servo_offset": plant.servo_offset[1] == -plant.servo_offset[3] > 0,
        "torque_spread": pp.torque_ratio[0] > bp.torque_ratio[0] > pp.torque_ratio[1],
        "arm_misalignment": math.isclose(sum(pp.arm), sum(bp.arm))
        and pp.arm[0] - pp.arm[1] == pytest.approx(1e-3 * size),
        "friction": pp.friction_pitch == pytest.approx(size * bp.friction_pitch),
        "noise": np.allclose(plant.sensor_noise,
                             size * np.radians([0.2, 0.2, 1, 1])),
        "delay": plant.sensor_delay == size,
    }
    assert moved[effect]
    # every other part stays the bench's
    others = {k: v for k, v in {
        "backlash": np.any(plant.backlash), "servo_offset": np.any(plant.servo_offset),
        "noise": np.any(plant.sensor_noise), "delay": plant.sensor_delay != 0,
        "torque_spread": pp.torque_ratio != bp.torque_ratio, "arm_misalignment": pp.arm != bp.arm,
        "friction": pp.friction_pitch != bp.friction_pitch}.items() if k != effect}
    assert not any(others.values()), others
