"""Compiled records (tiltbench.records): fields declared once, built by name, checked."""

from __future__ import annotations

import gymnasium as gym
import numba
import numpy as np
import pytest
from numba.experimental import structref

import tiltbench  # noqa: F401 - registers the environments
from tiltbench.control.flight import FLIGHT, Flight
from tiltbench.envs.period import PERIOD
from tiltbench.records import Record, RecordType
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.actuators import ACTUATORS


@structref.register
class _PairType(RecordType):
    pass


class _Pair(structref.StructRefProxy):
    pass


@numba.njit(cache=False)
def _new_pair(a, n):  # pragma: no cover
    return _Pair(a, n)


PAIR = Record("pair", {"a": "f8[:]", "n": "i8"}, _Pair, _PairType, _new_pair)


@numba.njit
def _read(p):  # pragma: no cover
    return p.a.sum() * p.n


def test_a_record_is_built_by_name_and_read_by_name():
    p = PAIR.make(n=3, a=np.array([1.0, 2.0]))  # any order of keywords
    assert _read(p) == 9.0


@pytest.mark.parametrize("values, message", [
    ({"a": np.zeros(2)}, "missing fields \\['n'\\]"),
    ({"a": np.zeros(2), "n": 1, "m": 2}, "unknown fields \\['m'\\]"),
    ({"a": np.zeros(2, np.float32), "n": 1}, "a: expected f8\\[:\\]"),
    ({"a": np.zeros((2, 2)), "n": 1}, "a: expected f8\\[:\\]"),
    ({"a": np.zeros(4)[::2], "n": 1}, "a: expected f8\\[:\\]"),  # not contiguous
    ({"a": np.zeros(2), "n": 1.0}, "n: expected i8"),
    ({"a": np.zeros(2), "n": True}, "n: expected i8"),
    ({"a": [0.0, 1.0], "n": 1}, "a: expected f8\\[:\\]"),
])
def test_a_missing_unknown_or_mistyped_field_fails_by_name(values, message):
    with pytest.raises(ValueError, match=message):
        PAIR.make(**values)


def test_a_constructor_that_disagrees_with_the_fields_fails_at_declaration():
    @structref.register
    class _OtherType(RecordType):
        pass

    class _Other(structref.StructRefProxy):
        pass

    def reordered(n, a):  # pragma: no cover
        return _Other(n, a)

    with pytest.raises(TypeError, match="not the declared fields"):
        Record("other", {"a": "f8[:]", "n": "i8"}, _Other, _OtherType, reordered)
    with pytest.raises(ValueError, match="kind: unknown"):
        Record("other", {"a": "f4[:]"}, _Other, _OtherType, lambda a: a)


def test_the_period_and_flight_records_declare_what_their_kernels_read():
    assert list(PERIOD.fields)[:6] == ["centre", "half", "about_trim", "lower", "upper",
                                       "flight"]
    assert PERIOD.fields["flight"] is FLIGHT
    assert FLIGHT.fields["act"] is ACTUATORS
    assert {"hist", "y1", "y2", "num", "den"} <= set(ACTUATORS.fields)
    assert {"rk4", "steps", "stuck", "play", "history", "error", "draw", "wind",
            "extra"} <= set(FLIGHT.fields)


def test_the_flight_record_follows_the_actuator_arrays_a_reset_replaces():
    veh = make_vehicle("pvtol")
    flight = Flight(veh, 2, veh.control_dt)
    first, model = flight.record(), flight.act.record()
    assert flight.record() is first  # nothing replaced: the same record
    flight.act.reset(veh.trim()[1])  # replaces the actuator model's state arrays
    assert flight.record() is not first and flight.act.record() is not model
    assert flight.record() is flight.record()  # built once after the reset


def test_an_env_builds_its_period_record_by_name():
    env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator")
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    assert isinstance(env.unwrapped.core._period, PERIOD.proxy)
