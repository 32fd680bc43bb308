"""The seed presets in wind: still air against MIL-HDBK-1797's light, moderate, severe turbulence.

    python benchmarks/wind.py [--seeds 3] [--jobs 2] [--out docs/measurements/wind.json]

Flies ``tiltbench bench --preset P --scenarios S --wind LEVEL --seeds N`` for the quad-plane
(seed 001 §4.4 manoeuvre, INDI) and the tiltrotor (seed 002 transition) presets at every level
of :data:`tiltbench.eval.runs.WINDS`: seed 0 the design model, seeds > 0 a drawn plant, each in
a headwind of the level's ``W_20`` (:func:`tiltbench.eval.runs.run_wind`) plus the level's
Dryden turbulence (:mod:`tiltbench.control.wind`). The allocators and controllers do not know
the wind. Writes the per-run metrics that matter (success, failure, tracking MSE per channel) to
``--out`` and prints the Markdown table of ``docs/plants.md`` (success count and median tracking
MSE over the seeds per allocator and level).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from tiltbench.eval.bench import run_bench
from tiltbench.eval.runs import WINDS

PRESETS = {"quadplane": ("quadplane-paper", "manoeuvre", ("x", "z", "theta")),
           "tiltrotor": ("tiltrotor-paper", "transition", ("vx", "z", "theta"))}
"""Preset, the scenario flown (the seed's manoeuvre, not the preset's landing) and the
tracking channels reported, per vehicle."""


def table(doc: dict) -> str:
    """The Markdown table of a results document (``docs/plants.md``)."""
    lines = []
    for vehicle, (_, _, channels) in PRESETS.items():
        rows = [r for r in doc["runs"] if r["vehicle"] == vehicle]
        head = ["allocator"] + [f"{w}: ok / {' · '.join(channels)} MSE" for w in WINDS]
        lines += [f"**{vehicle}** ({doc['seeds']} seeds; MSE medians over the seeds, "
                  "units of `tiltbench bench`'s report)", "",
                  "| " + " | ".join(head) + " |", "|---" + "|---:" * len(WINDS) + "|"]
        for alloc in dict.fromkeys(r["allocator"] for r in rows):
            cells = [f"`{alloc}`"]
            for w in WINDS:
                runs = [r for r in rows if r["allocator"] == alloc and r["wind"] == w]
                ok = sum(bool(r["success"]) for r in runs)
                mse = [np.median([r["tracking_mse"].get(c, np.nan) for r in runs])
                       for c in channels]
                cells.append(f"{ok}/{len(runs)} / " + " · ".join(f"{m:.3g}" for m in mse))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="docs/measurements/wind.json")
    args = ap.parse_args()
    t0 = time.perf_counter()
    runs = []
    for vehicle, (preset, scenario, _) in PRESETS.items():
        for wind in WINDS:
            doc = run_bench(preset, vehicles=[vehicle], scenarios=[scenario], seeds=args.seeds,
                            jobs=args.jobs, progress=False, plots=False, wind=wind)
            for r in doc["runs"]:
                m = r["metrics"]
                runs.append({"vehicle": vehicle, "allocator": r["allocator"],
                             "scenario": r["scenario"], "wind": wind,
                             "seed": r["seed"], "success": bool(m.get("success")),
                             "failure": m.get("failure"), "error": r["error"],
                             "tracking_mse": m.get("tracking_mse", {}),
                             "wind_model": (r.get("plant") or {}).get("wind")})
    out = {"command": f"python benchmarks/wind.py --seeds {args.seeds} --jobs {args.jobs} "
                      f"--out {args.out}",
           "seeds": args.seeds, "created": time.strftime("%Y-%m-%d"),
           "wall_s": time.perf_counter() - t0, "runs": runs}
    Path(args.out).write_text(json.dumps(out, indent=1, default=float) + "\n")
    print(table(out))


if __name__ == "__main__":
    main()
