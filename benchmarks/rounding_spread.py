"""How far rounding alone moves each committed benchmark result (:mod:`tiltbench.eval.rounding`).

    python benchmarks/rounding_spread.py [--repeats 3] [--jobs 2] \
        [--out docs/measurements/rounding_spread.json]

Every run of the committed results that ``tests/test_committed_figures.py`` re-flies (the
drawn-plant presets ``docs/measurements/plants/<vehicle>/results.json`` and the default
benchmark ``docs/measurements/bench_all.json``) and the first held-out episode of every
shipped agent (``tests/test_shipped_policies.py``) is flown ``--repeats`` times with its
commands perturbed at rounding level; each metric's largest deviation from the committed
number is written with the command, machine and date. Re-run it whenever one of those
results files is re-measured (the test checks that the dates match). ``--agents NAME ...``
measures only those shipped agents and writes them into the existing file (a newly shipped
agent), recording that update's command, machine and date under ``updates``.
``--results REL ... --before DIR`` does the same for results files re-measured with more runs
(e.g. more ``--seeds``): ``DIR`` holds the files as they were when their spread was measured
(same relative paths); a run that agrees with its version there within its measured spread
(the check of ``tests/test_committed_figures.py``) keeps its spread, every other run (all of a
file new to the spread) is measured.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ("plants/pvtol/results.json", "plants/quadplane/results.json",
           "plants/quadrotor/results.json", "plants/tiltrotor/results.json", "bench_all.json")
"""The committed results measured, relative to ``docs/measurements``."""


def shipped_spread(name: str, repeats: int) -> dict[str, Any]:
    """A shipped agent's first held-out episode (as its test flies it), rounded differently."""
    from tiltbench.eval.policies import evaluate, sb3_policy
    from tiltbench.eval.rounding import POLICY_EPS, Rounded, deviations
    from tiltbench.training import load_policy
    from tiltbench.training.policy import first_evaluation

    pol = load_policy(name)
    scenario, seed, want = first_evaluation(name)
    key = f"{scenario}/{seed}"
    flown = []
    for s in range(1, repeats + 1):
        got = evaluate(pol.env_id, lambda env, s=s: Rounded(sb3_policy(pol.model,
                                                                       pol.normalisation),
                                                            POLICY_EPS, s),
                       pol.env_kwargs, [scenario], seeds=[seed])
        flown.append(got["per_scenario"][key])
    strip = lambda r: {"metrics": {k: r[k] for k in ("return", "tracking_mse",  # noqa: E731
                                                     "cross_coupling_mse")}}
    return {"episode": key, "repeats": repeats,
            "outcome_stable": all(r["terminated"] == want["terminated"] for r in flown),
            "deviation": deviations([strip(r) for r in flown], strip(want))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "docs" / "measurements" /
                                         "rounding_spread.json"))
    ap.add_argument("--agents", nargs="+", help="only these shipped agents, into the existing "
                    "file")
    ap.add_argument("--results", nargs="+", help="only these results files (relative to "
                    "docs/measurements), into the existing file; needs --before")
    ap.add_argument("--before", help="folder with those files as their spread measured them")
    args = ap.parse_args(argv)
    if args.agents:
        return _update_agents(args, argv)
    if args.results:
        if not args.before:
            ap.error("--results needs --before")
        return _update_results(args, argv)
    from tiltbench.eval.rounding import rounding_spread
    from tiltbench.executor import TaskStore, make_executor
    from tiltbench.training.policy import shipped_policies

    t0 = time.perf_counter()
    store = TaskStore(Path(args.out).with_suffix(".partial"))
    doc: dict[str, Any] = {
        "command": "python benchmarks/rounding_spread.py " + " ".join(argv or sys.argv[1:]),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "jobs": args.jobs},
        "repeats": args.repeats, "results": {}, "shipped_policies": {}}
    with make_executor("local", args.jobs) as ex:
        for rel in RESULTS:
            committed = json.loads((ROOT / "docs" / "measurements" / rel).read_text())
            spreads = ex.map(rounding_spread, [(r, args.repeats) for r in committed["runs"]],
                             desc=rel, progress=True, store=store, unit="run")
            doc["results"][rel] = {"created": committed["created"], "runs": spreads}
        names = shipped_policies()
        spreads = ex.map(shipped_spread, [(n, args.repeats) for n in names],
                         desc="shipped agents", progress=True, store=store, unit="agent")
        doc["shipped_policies"] = dict(zip(names, spreads, strict=True))
    wall = time.perf_counter() - t0  # printed only: a resumed run measured part of the work
    from tiltbench.artefacts import atomic_write_json
    atomic_write_json(args.out, doc)
    store.clear()
    unstable = [(rel, s["key"]) for rel, d in doc["results"].items() for s in d["runs"]
                if not s["outcome_stable"]]
    print(f"{args.out}: {sum(len(d['runs']) for d in doc['results'].values())} runs, "
          f"{len(names)} agents in {wall:.0f} s; outcome moved by rounding: "
          f"{unstable or 'none'}")
    return 0


def _update_agents(args: argparse.Namespace, argv: list[str] | None) -> int:
    """Measure ``args.agents`` and write them into the existing ``args.out``."""
    from tiltbench.artefacts import atomic_write_json
    from tiltbench.executor import make_executor

    doc = json.loads(Path(args.out).read_text())
    with make_executor("local", args.jobs) as ex:
        spreads = ex.map(shipped_spread, [(n, args.repeats) for n in args.agents],
                         desc="shipped agents", progress=True, unit="agent")
    doc["shipped_policies"].update(dict(zip(args.agents, spreads, strict=True)))
    from tiltbench.artefacts import provenance

    doc.setdefault("updates", []).append({
        **provenance("python benchmarks/rounding_spread.py " + " ".join(argv or sys.argv[1:])),
        "jobs": args.jobs, "agents": list(args.agents)})
    atomic_write_json(args.out, doc)
    print(f"{args.out}: {len(args.agents)} agents updated")
    return 0


def _update_results(args: argparse.Namespace, argv: list[str] | None) -> int:
    """Measure the new or changed runs of ``args.results`` into the existing ``args.out``."""
    from tiltbench.artefacts import atomic_write_json, provenance
    from tiltbench.eval.bench import without_timings
    from tiltbench.eval.rounding import rounding_spread, run_differences
    from tiltbench.executor import make_executor

    doc = json.loads(Path(args.out).read_text())
    key = lambda r: (r["vehicle"], r["allocator"], r["scenario"], r["seed"])  # noqa: E731
    counts = {}
    with make_executor("local", args.jobs) as ex:
        for rel in args.results:
            committed = json.loads((ROOT / "docs" / "measurements" / rel).read_text())
            before = Path(args.before) / rel
            entry = doc["results"].get(rel, {"runs": []})  # a new file: every run measured
            old_doc = json.loads(before.read_text()) if before.exists() else {"runs": []}
            if entry["runs"] and entry["created"] != old_doc.get("created"):
                raise SystemExit(f"{rel}: --before holds another version than the one measured")
            old = {key(r): without_timings(r) for r in old_doc["runs"]}
            kept = {tuple(s["key"]): s for s in entry["runs"]}
            todo = [r for r in committed["runs"]
                    if key(r) not in kept or key(r) not in old
                    or run_differences(without_timings(r), old[key(r)], kept[key(r)], rel)]
            spreads = ex.map(rounding_spread, [(r, args.repeats) for r in todo], desc=rel,
                             progress=True, unit="run")
            kept.update({tuple(s["key"]): s for s in spreads})
            doc["results"][rel] = {"created": committed["created"],
                                   "runs": [kept[key(r)] for r in committed["runs"]]}
            counts[rel] = len(todo)
    doc.setdefault("updates", []).append({
        **provenance("python benchmarks/rounding_spread.py " + " ".join(argv or sys.argv[1:])),
        "jobs": args.jobs, "results": counts})
    atomic_write_json(args.out, doc)
    print(f"{args.out}: measured {counts}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
