"""Time to target: wall time and env steps until a training run first meets its target.

    python benchmarks/time_to_target.py RUN_DIR [RUN_DIR ...] [--out FILE.json]

Reads each run's ``run.json`` and ``evaluations.json`` (``tiltbench train`` writes them; the
periodic evaluation every ``eval_freq`` steps) and finds the first evaluation that meets the
target of its kind (docs/agents.md):

- a **residual** agent (it starts at the classical loop) evaluated on drawn plants
  (``--eval-plants N``): tracking MSE <= 0.8x the classical loop's on the same plants and
  episodes, held-axis MSE <= max(1.5x classical, 0.5 deg²);
- any other agent, on the design model: tracking MSE <= the classical loop's on the same
  episodes, held axes within the same bound. The classical loop is flown here on the
  evaluation's episodes (random steps from the evaluation seeds) at its own control rate,
  every control period, as the benchmark flies it: an agent that decides every
  ``action_repeat`` periods is not measured against the loop held as long (the training's
  own evaluations are; that weaker loop is kept as ``classical_at_agent_rate``). A residual
  agent's classical loop runs every period inside the environment already.

``train_seconds`` is the training's wall time to that evaluation with the evaluations'
own time left out where the run recorded it; for older runs it is read from the evaluations'
timestamps (evaluations included, a resumed run's pause left out; ``wall_from`` says
which). Prints a Markdown table; ``--out`` writes JSON with the command, machine and date.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from tiltbench.artefacts import provenance
from tiltbench.training.sb3 import evaluation_baseline

HELD_FLOOR = 0.5  # deg²: the held-axis bound never asks for less than this


def held_bound(classical: float) -> float:
    """The held-axis MSE an agent may leave: max(1.5x the classical loop's, 0.5 deg²)."""
    return max(1.5 * classical, HELD_FLOOR)


def _wall_clock(rows: list[dict]) -> list[tuple[float | None, str]]:
    """Training wall time at each evaluation, and how it is known.

    ``train_seconds`` where the run recorded it (evaluations left out); otherwise from the
    rows' timestamps (evaluations included): the sum of the gaps between evaluations, the
    first one taken as the median gap, and any gap over 5x the median (a run resumed later)
    counted as the median.
    """
    if rows and all("train_seconds" in r for r in rows):
        return [(float(r["train_seconds"]), "recorded") for r in rows]
    times = [float(r["time"]) for r in rows]
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    if not gaps:
        return [(None, "unknown")] * len(rows)
    median = sorted(gaps)[len(gaps) // 2]
    out, total = [], median
    out.append((total, "timestamps"))
    for g in gaps:
        total += g if g <= 5 * median else median
        out.append((total, "timestamps"))
    return out


def analyse(folder: Path) -> dict[str, Any]:
    """The run's target, baseline and the first evaluation meeting it (None: never)."""
    run = json.loads((folder / "run.json").read_text())
    rows = json.loads((folder / "evaluations.json").read_text())
    config = (folder / "config.yaml").read_text()
    import yaml

    train = yaml.safe_load(config)["train"]
    residual = run["action_mode"] == "residual"
    slow = None
    on_plants = residual and bool(rows) and "plants" in rows[0]
    if on_plants:
        base = rows[0]["plants"]["classical"]
        ratio = 0.8
    else:
        episodes = int(train["eval_episodes"])
        base = evaluation_baseline(run["env_id"], {**run["env_kwargs"], "action_repeat": 1},
                                   episodes)
        if int(run["env_kwargs"].get("action_repeat", 1)) > 1:
            slow = evaluation_baseline(run["env_id"], run["env_kwargs"], episodes)
        ratio = 1.0
    track_max = ratio * base["tracking_mse"]
    held_max = held_bound(base["cross_coupling_mse"])
    met = None
    best = None
    clock = _wall_clock(rows)
    for row, wall in zip(rows, clock, strict=True):
        m = row["plants"] if on_plants else row
        score = m["tracking_mse"] / base["tracking_mse"]
        if m["cross_coupling_mse"] <= held_max and m.get("terminated", 0) == 0:
            best = score if best is None else min(best, score)
            if m["tracking_mse"] <= track_max and met is None:
                met = {"timesteps": row["timesteps"], "train_seconds": wall[0],
                       "wall_from": wall[1],
                       "tracking_mse": m["tracking_mse"],
                       "cross_coupling_mse": m["cross_coupling_mse"]}
    return {"run": str(folder), "env_id": run["env_id"], "action_mode": run["action_mode"],
            "algo": run["algo"], "randomisation": run.get("randomisation", {}),
            "evaluated_on": "drawn plants" if on_plants else "design model",
            "target": {"tracking_ratio": ratio, "tracking_mse_max": track_max,
                       "held_mse_max": held_max},
            "classical": {k: base[k] for k in ("tracking_mse", "cross_coupling_mse")},
            **({"classical_at_agent_rate": {k: slow[k] for k in ("tracking_mse",
                                                                 "cross_coupling_mse")}}
               if slow is not None else {}),
            "evaluations": len(rows), "last_timesteps": rows[-1]["timesteps"] if rows else 0,
            "best_ratio_within_held_bound": best, "met": met}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", type=Path, help="folders tiltbench train wrote")
    p.add_argument("--out", help="write the rows as JSON")
    a = p.parse_args()
    rows = [analyse(folder) for folder in a.runs]
    print("| run | env | mode | algo | evaluated on | target (tracking) | met at steps | "
          "train wall [s] | best tracking ratio |\n|---|---|---|---|---|---|---:|---:|---:|")
    for r in rows:
        met, best = r["met"], r["best_ratio_within_held_bound"]
        wall = met and met["train_seconds"]
        when = (f"{met['timesteps']} | {'–' if wall is None else f'{wall:.0f}'}" if met else
                f"not met in {r['last_timesteps']} | –")
        print(f"| {Path(r['run']).name} | {r['env_id']} | {r['action_mode']} | {r['algo']} | "
              f"{r['evaluated_on']} | <= {r['target']['tracking_ratio']}x classical | {when} | "
              f"{'–' if best is None else f'{best:.2f}'} |")
    if a.out:
        doc = {**provenance(f"python benchmarks/time_to_target.py {' '.join(sys.argv[1:])}"),
               "rows": rows}
        with open(a.out, "w") as f:
            json.dump(doc, f, indent=1)


if __name__ == "__main__":
    main()
