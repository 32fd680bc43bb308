"""Every shipped agent loads, rebuilds its env and reproduces its committed final evaluation."""

from __future__ import annotations

import json

import pytest

from tiltbench.eval.policies import evaluate, sb3_policy
from tiltbench.training import load_policy
from tiltbench.training.policy import SHIPPED, shipped_policies
from tiltbench.training.sb3 import EVAL_SEED_BASE

pytestmark = pytest.mark.slow


def test_there_are_shipped_agents():
    assert {"pvtol-actuator-ppo", "quadplane-actuator-ppo", "quadplane-pseudo-ppo",
            "tiltrotor-transition-ppo"} <= set(shipped_policies())


@pytest.mark.parametrize("name", shipped_policies())
def test_shipped_agent_reproduces_its_metrics(name):
    """The first held-out episode of metrics.json (or of the training scenario, for an agent
    trained on one), flown again: same errors, same outcome."""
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
            assert got[key][ch] == pytest.approx(value, rel=1e-4, abs=1e-9), (key, ch)
    assert got["return"] == pytest.approx(want["return"], rel=1e-4)
