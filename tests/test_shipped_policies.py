"""Every shipped agent loads, rebuilds its env and reproduces its committed final evaluation."""

from __future__ import annotations

import json

import pytest

from tiltbench.eval.policies import evaluate, sb3_policy
from tiltbench.training import load_policy
from tiltbench.training.policy import SHIPPED, shipped_policies
from tiltbench.training.sb3 import EVAL_SEED_BASE

pytestmark = pytest.mark.slow

RETURN_RTOL, ERROR_FACTOR = 0.10, 2.5
"""How far a re-flown episode may move across CPUs (see the test): its return, relatively;
each channel's MSE, as a factor either way."""


def test_there_are_shipped_agents():
    assert {"pvtol-actuator-ppo", "pvtol-pseudo-ppo", "quadplane-actuator-ppo",
            "quadplane-pseudo-ppo", "quadrotor-actuator-ppo",
            "tiltrotor-transition-ppo"} <= set(shipped_policies())


@pytest.mark.parametrize("name", shipped_policies())
def test_shipped_agent_reproduces_its_metrics(name):
    """The first held-out episode of metrics.json (or of the training scenario, for an agent
    trained on one), flown again: the same outcome, the errors within ``RTOL``.

    On the machine that trained them the episodes repeated within 1e-4. On another CPU (an AMD
    EPYC without AVX-512) torch's and numpy's kernels round differently in the last bits and
    a policy's closed loop grows the difference, measured there: the quad-plane actuator
    agent's x MSE 0.02 % off, the tiltrotor agent's pitch MSE 0.4 %, and the quad-plane
    pseudo-mode agent's roll MSE 29.1 against 15.3 deg² and held yaw 116 against 54 deg² with
    the same outcome and a return 7 % lower: that agent's flight is not robust to rounding.
    So across CPUs the outcome is exact, the return within 10 % and every channel's MSE
    within a factor of 2.5.
    """
    pol = load_policy(name)
    metrics = json.loads((SHIPPED / name / "metrics.json").read_text())
    ev = metrics["evaluation"]
    scenario = (ev["held_out"] or ev["training_distribution"])[0]
    want = metrics["per_scenario"]["agent"][f"{scenario}/{EVAL_SEED_BASE}"]
    got = evaluate(pol.env_id, lambda env: sb3_policy(pol.model, pol.normalisation),
                   pol.env_kwargs, [scenario], seeds=[EVAL_SEED_BASE])
    got = got["per_scenario"][f"{scenario}/{EVAL_SEED_BASE}"]
    assert got["terminated"] == want["terminated"]
    for key in ("tracking_mse", "cross_coupling_mse"):
        assert got[key].keys() == want[key].keys()
        for ch, value in want[key].items():
            lo, hi = value / ERROR_FACTOR - 1e-6, value * ERROR_FACTOR + 1e-6
            assert lo <= got[key][ch] <= hi, (key, ch, got[key][ch], value)
    assert got["return"] == pytest.approx(want["return"], rel=RETURN_RTOL)
