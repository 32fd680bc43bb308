"""Every shipped agent loads, rebuilds its env and reproduces its committed final evaluation."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import tiltbench
from tiltbench.eval.policies import evaluate, sb3_policy
from tiltbench.eval.rounding import within_spread
from tiltbench.training import load_policy
from tiltbench.training.policy import first_evaluation, shipped_policies

pytestmark = pytest.mark.slow

SPREAD = Path(tiltbench.__file__).parent.parent / "docs" / "measurements" / "rounding_spread.json"
RTOL = 1e-4
"""The agreement of a re-flown episode on the machine that trained the agent (relative)."""


def test_there_are_shipped_agents():
    assert {"pvtol-actuator-ppo", "pvtol-pseudo-ppo", "quadplane-actuator-ppo",
            "quadplane-pseudo-ppo", "quadrotor-actuator-ppo",
            "tiltrotor-transition-ppo", "pvtol-residual-ppo",
            "quadrotor-residual-ppo", "quadrotor-residual-sac"} <= set(shipped_policies())


@pytest.mark.parametrize("name", shipped_policies())
def test_shipped_agent_reproduces_its_metrics(name):
    """The first held-out episode of metrics.json (or of the training scenario, for an agent
    trained on one), flown again: the same outcome (where rounding did not change it), the
    return and every channel's MSE within ``SPREAD_FACTOR`` (4) times the deviation that rounding
    alone caused (``docs/measurements/rounding_spread.json``, ``benchmarks/rounding_spread.py``:
    the actions perturbed at float32 rounding level), or within ``RTOL``.
    """
    pol = load_policy(name)
    scenario, seed, want = first_evaluation(name)
    key = f"{scenario}/{seed}"
    spread = json.loads(SPREAD.read_text())["shipped_policies"][name]
    assert spread["episode"] == key
    got = evaluate(pol.env_id, lambda env: sb3_policy(pol.model, pol.normalisation),
                   pol.env_kwargs, [scenario], seeds=[seed])
    got = got["per_scenario"][key]
    if spread["outcome_stable"]:
        assert got["terminated"] == want["terminated"]
    pairs = [("return", got["return"], want["return"])]
    for k in ("tracking_mse", "cross_coupling_mse"):
        assert got[k].keys() == want[k].keys()
        pairs += [(f"{k}.{ch}", got[k][ch], v) for ch, v in want[k].items()]
    for path, g, w in pairs:
        dev = spread["deviation"][path]
        assert within_spread(g, w, dev, RTOL, 1e-9), (path, g, w, dev)
