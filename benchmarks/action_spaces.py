"""Pseudo-control vs raw-actuator action spaces: PPO learning curves over training seeds.

    python benchmarks/action_spaces.py --env tiltbench/PVTOL-v0 --timesteps 300000 \
        --seeds 0 1 2 --arms actuator pseudo:svd pseudo:wls [--config SAME.yaml]

Each arm (``actuator``, or ``pseudo:<allocator>``) is trained with ``tiltbench train``'s
packaged config for the env and mode, overridden by ``--config`` for every arm alike (e.g.
the same episode length), at the same budget, once per seed. The script writes
``runs/<arm>-s<seed>/`` (each a ``tiltbench train`` folder), ``summary.json``, ``summary.md``
(final tracking and cross-coupling MSE, mean ± spread over seeds, wall time) and
``curves.png`` (evaluation tracking MSE, mean and min–max over seeds, against env steps and
against wall time).

Seeds or arms run apart (in parallel processes, on other machines, or an arm added later)
combine into one report: ``--merge A/summary.json B/summary.json --out DIR`` trains nothing;
each arm's runs are joined over the files (sorted by seed; a seed given twice for an arm is
an error), and ``--env``/``--timesteps`` name the report.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tiltbench.training.sb3 import train  # noqa: E402


def _arm(arm: str) -> tuple[str, str | None]:
    mode, _, alloc = arm.partition(":")
    if mode not in ("actuator", "pseudo"):
        raise SystemExit(f"arms: expected actuator or pseudo:<allocator>, got {arm!r}")
    return mode, alloc or None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="tiltbench/PVTOL-v0")
    ap.add_argument("--timesteps", type=int, default=300_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--arms", nargs="+", default=["actuator", "pseudo:svd", "pseudo:wls"])
    ap.add_argument("--out", default="action-spaces")
    ap.add_argument("--config", help="YAML overrides applied to every arm")
    ap.add_argument("--merge", nargs="+", metavar="SUMMARY_JSON",
                    help="combine these summary.json files into one report; trains nothing")
    args = ap.parse_args()
    out = Path(args.out)
    if args.merge:
        summary = merge_summaries([json.loads(Path(f).read_text()) for f in args.merge])
        seeds = sorted({r["seed"] for s in summary.values() for r in s["runs"]})
        _write(summary, out, args.env, args.timesteps, seeds)
        return
    summary: dict[str, dict] = {}
    for arm in args.arms:
        mode, alloc = _arm(arm)
        runs = []
        for seed in args.seeds:
            folder = out / "runs" / f"{arm.replace(':', '-')}-s{seed}"
            t0 = time.perf_counter()
            doc = train(args.env, "ppo", mode, allocator=alloc, timesteps=args.timesteps,
                        seed=seed, out=folder, progress=False, config=args.config)
            wall = time.perf_counter() - t0
            evals = json.loads((folder / "evaluations.json").read_text())
            runs.append({"seed": seed, "wall_s": wall, "train_s": doc["train_seconds"],
                         "tracking_mse": doc["agent"]["tracking_mse"],
                         "cross_coupling_mse": doc["agent"]["cross_coupling_mse"],
                         "terminated": doc["agent"]["terminated"],
                         "curve": [(e["timesteps"], e["time"], e["tracking_mse"])
                                   for e in evals]})
            print(f"{arm} seed {seed}: tracking {doc['agent']['tracking_mse']:.2f}, "
                  f"cross-coupling {doc['agent']['cross_coupling_mse']:.3f} deg², "
                  f"{wall:.0f} s", flush=True)
        summary[arm] = {"runs": runs, "classical": {
            k: doc["classical"][k] for k in ("tracking_mse", "cross_coupling_mse")}}
    _write(summary, out, args.env, args.timesteps, args.seeds)


def merge_summaries(parts: list[dict]) -> dict[str, dict]:
    """Join the arms of several ``summary.json`` documents.

    Args:
        parts: Parsed ``summary.json`` documents (``{arm: {"runs": [...], "classical": {...}}}``).

    Returns:
        One document: each arm's runs from every part, sorted by seed, the arm's
        ``classical`` entry from the first part that has the arm.

    Raises:
        ValueError: ``parts`` is empty, or an arm has the same seed in two parts.
    """
    if not parts:
        raise ValueError("parts: expected at least one summary")
    merged: dict[str, dict] = {}
    for part in parts:
        for arm, s in part.items():
            m = merged.setdefault(arm, {"runs": [], "classical": s["classical"]})
            have = {r["seed"] for r in m["runs"]}
            for r in s["runs"]:
                if r["seed"] in have:
                    raise ValueError(f"parts: arm {arm!r} has seed {r['seed']} twice")
                have.add(r["seed"])
                m["runs"].append(r)
    for m in merged.values():
        m["runs"].sort(key=lambda r: r["seed"])
    return merged


def _write(summary: dict[str, dict], out: Path, env: str, timesteps: int,
           seeds: list[int]) -> None:
    """``summary.json``, ``summary.md`` and ``curves.png`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    lines = [f"# {env}, PPO, {timesteps} steps, seeds {seeds}", "",
             "| arm | tracking MSE, mean (min–max) | cross-coupling MSE, mean (min–max) | "
             "train time [s] |", "|---|---|---|---:|"]
    for arm, s in summary.items():
        t = np.array([r["tracking_mse"] for r in s["runs"]])
        c = np.array([r["cross_coupling_mse"] for r in s["runs"]])
        w = np.mean([r["train_s"] for r in s["runs"]])
        lines.append(f"| {arm} | {t.mean():.2f} ({t.min():.2f}–{t.max():.2f}) | "
                     f"{c.mean():.3f} ({c.min():.3f}–{c.max():.3f}) | {w:.0f} |")
    classical = {arm: (s["classical"]["tracking_mse"], s["classical"]["cross_coupling_mse"])
                 for arm, s in summary.items()}
    if len(set(classical.values())) == 1:
        t, c = next(iter(classical.values()))
        lines += ["", f"Classical loop on the same episodes: tracking {t:.2f}, "
                  f"cross-coupling {c:.3f} (MSE in deg² / m²)."]
    else:  # each arm's env (its mode, its allocator) flown by the classical loop
        lines += ["", "Classical loop on each arm's episodes (MSE in deg² / m²): " + "; ".join(
            f"{arm} tracking {t:.2f}, cross-coupling {c:.3f}"
            for arm, (t, c) in classical.items()) + "."]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for k, (arm, s) in enumerate(summary.items()):
        n = min(len(r["curve"]) for r in s["runs"])
        steps = np.array([c[0] for c in s["runs"][0]["curve"][:n]])
        mse = np.array([[c[2] for c in r["curve"][:n]] for r in s["runs"]])
        wall = np.array([[c[1] - r["curve"][0][1] for c in r["curve"][:n]]
                         for r in s["runs"]]).mean(axis=0)
        for ax, x in ((axes[0], steps), (axes[1], wall)):
            ax.plot(x, mse.mean(axis=0), color=f"C{k}", label=arm)
            ax.fill_between(x, mse.min(axis=0), mse.max(axis=0), color=f"C{k}", alpha=0.2)
    axes[0].set_xlabel("environment steps")
    axes[1].set_xlabel("wall time since the first evaluation [s]")
    axes[0].set_ylabel("evaluation tracking MSE")
    axes[0].set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{env}: action spaces, PPO, mean and min–max over {len(seeds)} "
                 "seeds", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=90)
    print((out / "summary.md").read_text())


if __name__ == "__main__":
    main()
