"""Re-fly a trained agent's final evaluation after a change of the physics it is flown on.

    python benchmarks/reevaluate_agents.py NAME_OR_FOLDER [...]

The agent's network is unchanged: its ``metrics.json`` scenarios, episodes and seeds are
flown again (the agent, a random policy and the classical loop, as at the end of
``tiltbench train``: :func:`tiltbench.training.sb3.final_evaluation`) and the evaluation
fields are rewritten. The training fields (``timesteps``, ``train_seconds``) stay, and the
file records the re-evaluation's command, machine and date under ``reevaluated``; the
agents' training curves (``evaluations.json``) are what was measured during training. After
re-evaluating a shipped agent, re-run ``benchmarks/rounding_spread.py --agents NAME``.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from tiltbench.artefacts import atomic_write_json, provenance
from tiltbench.eval.policies import policy_folder, sb3_policy
from tiltbench.training import load_policy
from tiltbench.training.sb3 import evaluation_fields, final_evaluation


def reevaluate(name: str, command: str) -> dict[str, Any]:
    """Re-fly ``name``'s final evaluation and rewrite its ``metrics.json``; returns the file."""
    folder = policy_folder(name)
    path = folder / "metrics.json"
    doc = json.loads(path.read_text())
    pol = load_policy(folder)
    results = final_evaluation(pol.env_id, pol.env_kwargs,
                               lambda env: sb3_policy(pol.model, pol.normalisation),
                               int(doc["seed"]), list(doc["scenarios"]),
                               int(doc["episodes_per_scenario"]))
    doc.update(evaluation_fields(results))
    doc["reevaluated"] = provenance(command) | {
        "about": "the final evaluation re-flown with the trained network unchanged; "
                 "timesteps and train_seconds are the training's"}
    atomic_write_json(path, doc, default=float)
    return doc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("agents", nargs="+", help="shipped agent names or run folders")
    args = ap.parse_args(argv)
    command = "python benchmarks/reevaluate_agents.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    for name in args.agents:
        doc = reevaluate(name, command)
        a, c = doc["agent"], doc["classical"]
        print(f"{name}: agent tracking {a['tracking_mse']:.4g} (classical "
              f"{c['tracking_mse']:.4g}), terminated {a['terminated']} "
              f"(classical {c['terminated']})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
