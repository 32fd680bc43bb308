"""Write docs/results.md from the committed benchmark results (``--check``: compare only).

The page is the results of ``tiltbench bench`` on the shipped defaults (the ``all`` preset),
kept in ``docs/measurements/bench_all.json``: every run's metrics in one table, the seeds'
headline comparisons, and the command and machine the file records. The README's numbers are
its generated blocks (:func:`readme_blocks`: these headlines, and the shipped agents' final
evaluations from their ``metrics.json``), rewritten here too and checked by
``tests/test_docs.py``.

    python docs/make_results.py          # rewrite docs/results.md and the README's blocks
    python docs/make_results.py --check  # exit 1 if it is not current
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "docs" / "measurements" / "bench_all.json"
PAGE = ROOT / "docs" / "results.md"
README = ROOT / "README.md"
POLICIES = ROOT / "tiltbench" / "data" / "policies"


def _mean(per_channel: dict[str, float]) -> float:
    return sum(per_channel.values()) / len(per_channel) if per_channel else 0.0


def _run(doc: dict, vehicle: str, allocator: str, scenario: str) -> dict:
    (hit,) = [r for r in doc["runs"] if (r["vehicle"], r["allocator"], r["scenario"]) ==
              (vehicle, allocator, scenario)]
    return hit["metrics"]


def _relative(a: float, b: float) -> float:
    """``b`` against ``a`` [%] (negative: ``b`` is smaller)."""
    return 100 * (b - a) / a if a else 0.0


def _cross_theta(m: dict) -> float:
    return m["cross_coupling_mse"]["theta"]


def _energy_t2(m: dict) -> float:
    return m["allocation_energy_by_phase_j"]["transition_2"]


COMPARISONS = {
    "pvtol": ("mixer", "svd", "yaw_steps", _cross_theta, "pitch cross-coupling"),
    "quadplane": ("wls", "sqp", "manoeuvre", lambda m: m["tilt_variation"],
                  "tilt-command variation"),
    "tiltrotor": ("gi", "nullspace", "transition", _energy_t2,
                  "transition-II allocation energy"),
    "quadrotor": ("mixer", "sqp", "attitude_steps", lambda m: _mean(m["tracking_mse"]),
                  "tracking MSE"),
}
"""Each vehicle's headline: (reference allocator, the other, scenario, the metric, its name);
the comparison is the other's metric against the reference's [%]."""


def off_model(vehicle: str) -> dict[str, list[float]]:
    """A headline's comparison [%] on each drawn plant and with sensor noise alone.

    ``{"plants": [...], "noise": [...]}`` from ``docs/measurements/plants/<vehicle>/``
    (seeds > 0) and ``docs/measurements/headline_noise.json``; empty where not measured.
    """
    ref, other, scenario, metric, _ = COMPARISONS[vehicle]
    out: dict[str, list[float]] = {"plants": [], "noise": []}
    sources = {"plants": (ROOT / "docs" / "measurements" / "plants" / vehicle /
                          "results.json", "seed"),
               "noise": (ROOT / "docs" / "measurements" / "headline_noise.json",
                         "noise_seed")}
    for kind, (path, seed_key) in sources.items():
        if not path.exists():
            continue
        runs = [r for r in json.loads(path.read_text())["runs"]
                if r["vehicle"] == vehicle and r["scenario"] == scenario and r[seed_key] > 0
                and r["allocator"] in (ref, other) and (r.get("metrics") or {}).get("success")
                is not None and r.get("error") is None]
        by = {(r["allocator"], r[seed_key]): r["metrics"] for r in runs}
        for seed in sorted({s for _, s in by}):
            if (ref, seed) in by and (other, seed) in by:
                out[kind].append(_relative(metric(by[ref, seed]), metric(by[other, seed])))
    return out


def _spread(values: list[float]) -> str:
    mean = sum(values) / len(values)
    std = (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5
    return f"{mean:+.1f} ± {std:.1f} %"


def off_model_words(vehicle: str, on_model: float) -> str:
    """``; on N drawn plants …, with sensor noise alone …`` (and whether the sign flips)."""
    parts = []
    for kind, label in (("plants", "drawn plants"), ("noise", "noise seeds")):
        values = off_model(vehicle)[kind]
        if not values:
            continue
        mean = sum(values) / len(values)
        flip = " — the sign flips" if mean * on_model < 0 else ""
        what = (f"on {len(values)} {label}" if kind == "plants"
                else f"with sensor noise alone ({len(values)} {label})")
        parts.append(f"{what} {_spread(values)}{flip}")
    return ("; " + ", ".join(parts)) if parts else "; measured on the design model only"


def headlines(doc: dict) -> dict[str, str]:
    """The seeds' comparisons on the shipped benchmark, one sentence per vehicle.

    The design model's figures, then the same comparison on drawn plants and with sensor
    noise alone (:func:`off_model_words`).
    """
    out = {}
    mixer = _run(doc, "pvtol", "mixer", "yaw_steps")["cross_coupling_mse"]["theta"]
    svd = _run(doc, "pvtol", "svd", "yaw_steps")["cross_coupling_mse"]["theta"]
    out["pvtol"] = (f"PVTOL, yaw steps: pitch cross-coupling {svd:.3g} deg² with `svd` against "
                    f"{mixer:.3g} with the mixer ({_relative(mixer, svd):+.1f} %)")
    wls = _run(doc, "quadplane", "wls", "manoeuvre")["tilt_variation"]
    sqp = _run(doc, "quadplane", "sqp", "manoeuvre")["tilt_variation"]
    out["quadplane"] = (f"quad-plane manoeuvre: tilt commands vary {sqp:.3g} rad/s with `sqp` "
                        f"against {wls:.3g} with `wls` ({_relative(wls, sqp):+.1f} %)")
    gi = _run(doc, "tiltrotor", "gi", "transition")["allocation_energy_by_phase_j"]
    ns = _run(doc, "tiltrotor", "nullspace", "transition")["allocation_energy_by_phase_j"]
    out["tiltrotor"] = (f"tiltrotor transition II: `nullspace` spends "
                        f"{ns['transition_2'] / 1e3:.2f} kJ of allocation energy against "
                        f"{gi['transition_2'] / 1e3:.2f} with `gi` "
                        f"({_relative(gi['transition_2'], ns['transition_2']):+.1f} %)")
    mix = _mean(_run(doc, "quadrotor", "mixer", "attitude_steps")["tracking_mse"])
    q = _mean(_run(doc, "quadrotor", "sqp", "attitude_steps")["tracking_mse"])
    out["quadrotor"] = (f"quadrotor attitude steps: tracking MSE {q:.3g} deg² with `sqp`, "
                        f"{mix:.3g} with the mixer ({_relative(mix, q):+.1f} %)")
    for vehicle in out:
        ref, other, scenario, metric, _ = COMPARISONS[vehicle]
        on_model = _relative(metric(_run(doc, vehicle, ref, scenario)),
                             metric(_run(doc, vehicle, other, scenario)))
        out[vehicle] += off_model_words(vehicle, on_model)
    return out


def agents_table() -> list[str]:
    """The shipped agents against their classical loop, from each one's ``metrics.json``.

    The final evaluation ``tiltbench train`` wrote: the training distribution's random steps
    and the seeds' named scenarios, from evaluation seeds never used in training.
    """
    lines = ["| agent (`load_policy` / `--policy` name) | steps | tracking MSE, agent / "
             "classical | held-axis MSE, agent / classical |", "|---|---:|---:|---:|"]
    for folder in sorted(POLICIES.iterdir()):
        if not (folder / "metrics.json").exists():
            continue
        m = json.loads((folder / "metrics.json").read_text())
        a, c = m["agent"], m["classical"]
        lines.append(f"| `{folder.name}` | {m['timesteps'] / 1e6:.2g}M | "
                     f"{a['tracking_mse']:.3g} / {c['tracking_mse']:.3g} | "
                     f"{a['cross_coupling_mse']:.3g} / {c['cross_coupling_mse']:.3g} |")
    return lines


def _vehicle(env_id: str) -> str:
    """``tiltbench/PVTOL-v0`` -> ``PVTOL``."""
    return env_id.split("/")[-1].removesuffix("-v0")


def _met(row: dict) -> str:
    """A time-to-target row's first evaluation at its target, in words."""
    met = row["met"]
    if met is None:
        return f"not met in {row['last_timesteps']:,} steps"
    wall = "" if met["train_seconds"] is None else f", {met['train_seconds']:.0f} s"
    return f"{met['timesteps']:,} steps{wall}"


def _run_label(run: str) -> str:
    """A run folder as the README names it: a shipped agent's name, else its measurement path."""
    for prefix in ("tiltbench/data/policies/", "docs/measurements/"):
        run = run.removeprefix(prefix)
    return run


def fastest_to_target() -> list[str]:
    """Per environment, the run of time_to_target.json that met its target soonest."""
    doc = _measured("time_to_target.json")
    if doc is None:
        return []
    def seconds(row: dict) -> float:  # a met row of unknown wall time sorts last
        wall = row["met"]["train_seconds"]
        return float("inf") if wall is None else wall

    best: dict[str, dict | None] = {}
    for row in doc["rows"]:
        env = _vehicle(row["env_id"])
        if row["met"] is None:
            best.setdefault(env, None)
            continue
        old = best.get(env)
        if old is None or seconds(row) < seconds(old):
            best[env] = row
    lines = []
    for env, row in sorted(best.items()):
        if row is None:
            lines.append(f"- {env}: no run meets its target")
            continue
        lines.append(f"- {env}: `{_run_label(row['run'])}` ({row['action_mode']}, "
                     f"{row['algo'].upper()}, on the {row['evaluated_on']}) at {_met(row)}")
    return lines


def readme_blocks(doc: dict) -> dict[str, str]:
    """The README's generated blocks, by marker name."""
    return {"benchmark": "\n".join(f"- {text}." for text in headlines(doc).values()),
            "agents": "\n".join(agents_table()),
            "time_to_target": "\n".join(fastest_to_target())}


def with_blocks(text: str, blocks: dict[str, str]) -> str:
    """``text`` with each ``<!-- results:NAME -->`` … ``<!-- /results -->`` block replaced."""
    for name, body in blocks.items():
        start, end = f"<!-- results:{name} -->", "<!-- /results -->"
        i = text.index(start) + len(start)
        j = text.index(end, i)
        text = text[:i] + "\n" + body + "\n" + text[j:]
    return text


def page(doc: dict) -> str:
    """The Markdown of docs/results.md."""
    m = doc["machine"]
    lines = [
        "# Results: the benchmark on the shipped defaults",
        "",
        "Generated by `python docs/make_results.py` from "
        "[measurements/bench_all.json](measurements/bench_all.json); do not edit by hand.",
        "",
        "| recorded | |",
        "|---|---|",
        f"| command | `{doc['command']}` |",
        f"| created | {doc['created']} |",
        f"| machine | {m['platform']}, Python {m['python']}, {m['cpus']} CPUs, "
        f"{m['jobs']} jobs |",
        f"| wall time | {doc['wall_s']:.0f} s for {len(doc['runs'])} runs |",
        "",
        "## The seeds' comparisons",
        "",
        *[f"- {text}." for text in headlines(doc).values()],
        "",
        "## Every run",
        "",
        "Tracking and cross-coupling MSE are means over the commanded and the held channels "
        "(deg² for angles, m² for positions); *at a bound* is the fraction of time any "
        "actuator command sits at a bound; tilt variation is the mean absolute rate of the "
        "tilt commands [rad/s]; solve time is the median of the allocator's calls [µs] on "
        "the machine above.",
        "",
        "| vehicle | allocator | scenario | tracking MSE | cross-coupling MSE | at a bound "
        "| tilt variation [rad/s] | solve [µs] | flown |",
        "|---|---|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in doc["runs"]:
        x = r["metrics"]
        lines.append(
            f"| {r['vehicle']} | `{r['allocator']}` | {r['scenario']} | "
            f"{_mean(x['tracking_mse']):.4g} | {_mean(x['cross_coupling_mse']):.4g} | "
            f"{100 * x['saturation_fraction']:.1f} % | {x['tilt_variation']:.3g} | "
            f"{x['solve_time_us_median']:.1f} | {'yes' if x['success'] else 'no'} |")
    lines += ["", "The full report `tiltbench bench` wrote beside it, with its figures' "
              "captions: [measurements/bench_all_report.md](measurements/bench_all_report.md).",
              "", *cold_start(), *full_box(), *sqp_path(), *rounding(), *noise_energy(),
              *time_to_target(), *results_index()]
    return "\n".join(lines)


def cold_start() -> list[str]:
    """The first calls in a new process (``benchmarks/bench_cold_start.py``), warm and cold."""
    runs = {name: json.loads(p.read_text()) for name in ("warm", "cold")
            if (p := ROOT / "docs" / "measurements" / f"cold_start_{name}.json").exists()}
    if not runs:
        return []
    lines = ["## The first calls in a new process", "",
             "Each in a fresh process, by `benchmarks/bench_cold_start.py`: *warm* with the "
             "caches earlier runs left, *cold* with empty ones (the first run after an "
             "install). Per vehicle one process builds every allocator in turn and calls it "
             "once, so the first allocator of a process also pays for the kernels the others "
             "share; the processes of one run share the cache folder, so in a cold run the "
             "first vehicle compiles what the next ones load. Kernels are cached per version "
             "of the package's sources (`tiltbench/cache.py`).", ""]
    for name, doc in runs.items():
        m = doc["machine"]
        lines += [f"**{name}** (`{doc['command']}`, {doc['date']}, {m['cpus']} CPUs): "
                  f"`import tiltbench` {doc['import_s']:.2f} s.", "",
                  "| vehicle | construction + first `allocate()` of each allocator [s] |",
                  "|---|---|"]
        for v, rows in doc["allocators_s"].items():
            cells = ", ".join(f"`{a}` {s:.1f}" for a, s in rows.items())
            lines.append(f"| {v} | {cells} |")
        lines += ["", "| environment | `gym.make` + `reset` + first `step` [s], pseudo / "
                  "actuator |", "|---|---|"]
        for env_id, r in doc["envs_s"].items():
            lines.append(f"| {env_id} | {r['pseudo']:.1f} / {r['actuator']:.1f} |")
        lines.append("")
    return lines


def _measured(name: str) -> dict | None:
    """A results file of docs/measurements (None where it is not there)."""
    path = ROOT / "docs" / "measurements" / name
    return json.loads(path.read_text()) if path.exists() else None


def full_box() -> list[str]:
    """``neural`` against ``sqp`` over the whole actuator box (``benchmarks/bench_full_box.py``)."""
    doc = _measured("full_box_quadplane.json")
    if doc is None:
        return []
    ref = all("ipopt_iterations_median" in r for r in doc["groups"].values())
    exact = all("sqp_exact_median_us" in r for r in doc["groups"].values())
    lines = ["## `neural` and `sqp` over the whole actuator box", "",
             f"By `{doc['command']}` ({doc['created'][:10]}, {doc['machine']['cpus']} CPUs): "
             f"{doc['draws']} {doc['vehicle']} demands from actuators drawn anywhere in their "
             "bounds (not the training ranges), ±20 % off what those actuators give; *met*: "
             "`sqp` reported `optimal`, *not met*: `infeasible_demand` or `max_iterations`. "
             "Time per `allocate()` call [µs]" + (
                 f" (the allocators take turns, {doc['block']} consecutive draws each)"
                 if doc.get("block", 1) > 1 else " (the allocators alternate draw by draw)")
             + "; `sqp`'s iterations (median, and the share at "
             "its cap of 60" + (", and of those at the cap the share with an actuator at a "
             "bound" if all("sqp_at_cap_with_bound_fraction" in r for r in doc["groups"].values())
             else "") + ")" + ("; IPOPT (the reference solver, exact Hessian, tolerance "
             "1e-12) from the same start: its iterations, and `sqp`'s eq. 9 cost above "
             "IPOPT's (median / 90th percentile, relative)" if ref else "") + "." + (
             " *Exact Hessian throughout*: `sqp` with `gauss_newton_iterations=0` (no "
             "Gauss–Newton phase) on the same draws, its time per call and iterations."
             if exact else ""), "",
             "| draws | n | `sqp` median / p99 | `neural` median / p99 | `sqp` / `neural` "
             "(medians) | `neural` out of range or fallback | `sqp` iterations (at cap) |"
             + (" exact Hessian throughout: median / p99, iterations (at cap) |" if exact else "")
             + (" IPOPT iterations | `sqp` cost above IPOPT |" if ref else ""),
             "|---|---:|---:|---:|---:|---:|---:|" + ("---:|" if exact else "")
             + ("---:|---:|" if ref else "")]
    for g, r in doc["groups"].items():
        line = (f"| {g} | {r['n']} | {r['sqp_median_us']:.0f} / {r['sqp_p99_us']:.0f} | "
                f"{r['neural_median_us']:.0f} / {r['neural_p99_us']:.0f} | "
                f"{r['ratio_median']:.1f}× | {100 * r['neural_fallback_fraction']:.1f} % | "
                f"{r['sqp_iterations_median']:.0f} ({100 * r['sqp_at_cap_fraction']:.0f} %"
                + ("" if r.get("sqp_at_cap_with_bound_fraction") is None else
                   f"; {100 * r['sqp_at_cap_with_bound_fraction']:.0f} % at a bound") + ") |")
        if exact:
            line += (f" {r['sqp_exact_median_us']:.0f} / {r['sqp_exact_p99_us']:.0f}, "
                     f"{r['sqp_exact_iterations_median']:.0f} "
                     f"({100 * r['sqp_exact_at_cap_fraction']:.0f} %) |")
        if ref:
            line += (f" {r['ipopt_iterations_median']:.0f} | "
                     f"{r['sqp_cost_above_ipopt_median']:.1e} / "
                     f"{r['sqp_cost_above_ipopt_p90']:.1e} |")
        lines.append(line)
    if "caps" in doc:
        lines += ["", "`sqp` with a tighter iteration cap on the same draws (`--caps`): time per "
                  "call [µs] and the eq. 9 cost of its answer above the converged one (`sqp` "
                  "with a 1000-iteration cap from the same start; relative, median / 90th "
                  "percentile). Every iteration lowers the cost, so the gap can only shrink "
                  "as the cap grows.", "",
                  "| cap | draws | `sqp` median / p99 | cost above converged |",
                  "|---:|---|---:|---:|"]
        for c, rows in doc["caps"].items():
            for g, r in rows.items():
                lines.append(f"| {c} | {g} | {r['median_us']:.0f} / {r['p99_us']:.0f} | "
                             f"{r['cost_above_converged_median']:.1e} / "
                             f"{r['cost_above_converged_p90']:.1e} |")
    return [*lines, ""]


def sqp_path() -> list[str]:
    """Where ``sqp``'s full-box iterations go (``benchmarks/sqp_path.py``)."""
    doc = _measured("sqp_path_quadplane.json")
    if doc is None:
        return []
    lines = ["### Where `sqp`'s iterations go", "",
             f"By `{doc['command']}` ({doc['created'][:10]}): {doc['draws']} of the same "
             f"{doc['vehicle']} draws, each solved to convergence from `u0` and stopped after "
             "each row's iterations, with the exact Hessian from the first iteration and "
             "with the default's Gauss–Newton iterations first. Over the draws still "
             "iterating there: the eq. 9 cost above the converged one (relative, median), the "
             "share of the distance from `u0` to the converged actuators still to go "
             "(normalised units, median), how often the exact eq. 9 Hessian at the iterate has "
             "a negative eigenvalue (where the exact-Hessian iteration uses the eigenvalues' "
             "magnitudes), and the median lowest eigenvalue of those against the actuator "
             f"term's own curvature 2 min(γ_u W_u²) = {doc['actuator_curvature']:.2g}.", "",
             "| iterating | converged in (median / p90) | after | draws still iterating | "
             "cost above converged | distance left | Hessian indefinite | "
             "lowest eigenvalue / actuator curvature |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for method, m in doc["methods"].items():
        first = True
        for k, r in m["probes"].items():
            if not r["n"]:
                continue
            low = r["lowest_over_actuator_curvature_median"]
            head = (f"| {method} | {m['iterations_median']:.0f} / {m['iterations_p90']:.0f} "
                    if first else "| | ")
            first = False
            lines.append(head + f"| {k} | {r['n']} | {r['cost_above_converged_median']:.1e} | "
                         f"{100 * r['distance_left_median']:.0f} % | "
                         f"{100 * r['indefinite_fraction']:.0f} % | "
                         f"{'–' if low is None else f'{low:.0f}'} |")
    lines += ["", "At the converged points the Hessian is indefinite at " + " and ".join(
        f"{100 * m['converged']['indefinite_fraction']:.0f} % ({method})"
        for method, m in doc["methods"].items()) + " of the draws.", ""]
    return lines


def noise_energy() -> list[str]:
    """Seed 002's transition-II saving under noise (``benchmarks/tiltrotor_noise_energy.py``)."""
    doc = _measured("tiltrotor_noise_energy.json")
    if doc is None:
        return []
    lines = ["## Seed 002's saving under navigation noise", "",
             f"By `{doc['command']}` ({doc['created'][:10]}): the tiltrotor transition on the "
             "design model with measurement noise only (benchmarks/tiltrotor_noise_energy.py "
             f"says each case; *estimator*: errors correlated over {doc['tau_s']:g} s, "
             f"*MEMS gyro*: {doc['gyro_deg_s']:g} deg/s). Saving: `nullspace`'s "
             "transition-II allocation energy below `gi`'s, mean ± std over the noise seeds; "
             "*saturated*: the share of transition-II periods `gi` reported `saturated`; "
             "*fan at 0*: the share its fan command sat at the lower bound; *demand RMS*: "
             "`gi`'s moment demand, roll / pitch / yaw [N m].", "",
             "| case | saving [%] | `gi` [J] | `nullspace` [J] | saturated | fan at 0 "
             "| demand RMS [N m] |", "|---|---:|---:|---:|---:|---:|---|"]
    for case, d in doc["cases"].items():
        gi = [r for k, r in d["runs"].items() if k.startswith("gi/")]
        ns = [r for k, r in d["runs"].items() if k.startswith("nullspace/")]

        def mean(rs: list, key: str) -> float:
            return sum(r[key] for r in rs) / len(rs)

        rms = " / ".join(f"{sum(r['demand_rms'][k] for r in gi) / len(gi):.2f}"
                         for k in range(3))
        lines.append(f"| {case} | {d['saving_mean']:.1f} ± {d['saving_std']:.1f} | "
                     f"{mean(gi, 'energy_j'):.0f} | {mean(ns, 'energy_j'):.0f} | "
                     f"{100 * mean(gi, 'saturated_fraction'):.0f} % | "
                     f"{100 * mean(gi, 'fan_at_lower_fraction'):.0f} % | {rms} |")
    return [*lines, ""]


def rounding() -> list[str]:
    """How far rounding moves the committed runs (``benchmarks/rounding_spread.py``)."""
    doc = _measured("rounding_spread.json")
    if doc is None:
        return []
    lines = ["## How far rounding moves a result", "",
             f"By `{doc['command']}` ({doc['created'][:10]}): every committed run flown "
             f"{doc['repeats']} more times with its commands perturbed at rounding level "
             "(`tiltbench/eval/rounding.py`); the slow tests compare a re-run within four times "
             "these deviations or 1e-6, whichever is wider (docs/benchmark.md). *Chaotic* "
             "runs are those whose tracking MSE moved by more than 1e-6 relative.", "",
             "| results | runs | chaotic | outcome changed | largest tracking-MSE move |",
             "|---|---:|---:|---:|---:|"]
    for rel, entry in doc["results"].items():
        committed = json.loads((ROOT / "docs" / "measurements" / rel).read_text())
        by_key = {(r["vehicle"], r["allocator"], r["scenario"], r["seed"]): r
                  for r in committed["runs"]}
        moves = []
        for s in entry["runs"]:
            track = (by_key[tuple(s["key"])].get("metrics") or {}).get("tracking_mse") or {}
            rel_moves = [s["deviation"].get(f"tracking_mse.{ch}", 0.0) / max(abs(v), 1e-12)
                         for ch, v in track.items()]
            moves.append(max(rel_moves, default=0.0))
        unstable = sum(not s["outcome_stable"] for s in entry["runs"])
        lines.append(f"| {rel} | {len(moves)} | {sum(m > 1e-6 for m in moves)} | {unstable} | "
                     f"{100 * max(moves, default=0.0):.2g} % |")
    agents = doc.get("shipped_policies") or {}
    if agents:
        lines += ["", "| shipped agent | outcome changed | largest move of a channel's MSE "
                  "[deg², m²] |", "|---|---|---:|"]
        for name, s in agents.items():
            worst = max((v for k, v in s["deviation"].items() if k != "return"), default=0.0)
            lines.append(f"| {name} | {'yes' if not s['outcome_stable'] else 'no'} | "
                         f"{worst:.3g} |")
    return [*lines, ""]


def time_to_target() -> list[str]:
    """Every run of ``benchmarks/time_to_target.py``'s file: when it first met its target."""
    doc = _measured("time_to_target.json")
    if doc is None:
        return []
    lines = ["## Time to target", "",
             f"By `python benchmarks/time_to_target.py` ({doc['created'][:10]}, the full "
             "command in the index below): the env steps and training seconds until a run's "
             "periodic evaluation first meets its target. A residual agent must track at 0.8x "
             "the classical loop on three drawn plants, any other agent at the tracking of the "
             "classical loop flown every control period on the design model "
             "(`classical_at_agent_rate` in the file: the loop held for the agent's "
             "`action_repeat`, as the training's evaluations fly it), both with held axes "
             "within max(1.5x the "
             "loop's, 0.5 deg²) and no episode ended early. Training seconds leave the "
             "evaluations out where the run recorded them (*recorded*); for older runs they "
             "are read from the evaluations' timestamps, evaluations included. Which runs "
             "shared the cores with others: [agents.md](agents.md#residual-agents).", "",
             "| vehicle | run | mode | algorithm | evaluated on | target met at | seconds from "
             "| best tracking ratio within the held bound |",
             "|---|---|---|---|---|---|---|---:|"]
    for row in doc["rows"]:
        best = row["best_ratio_within_held_bound"]
        wall = (row["met"] or {}).get("wall_from", "")
        lines.append(f"| {_vehicle(row['env_id'])} | `{row['run']}` | {row['action_mode']} | "
                     f"{row['algo'].upper()} | {row['evaluated_on']} | {_met(row)} | {wall} | "
                     f"{'–' if best is None else f'{best:.2f}'} |")
    return [*lines, ""]


def results_index() -> list[str]:
    """Every committed results file that records its command: what made it, where, when."""
    lines = ["## Every results file", "",
             "Each guide's tables come from one of these files (the tests check the tables "
             "against them); each file records the command that wrote it.", "",
             "| file | command | machine | date |", "|---|---|---|---|"]
    for path in sorted((ROOT / "docs" / "measurements").rglob("*.json")):
        doc = json.loads(path.read_text())
        if not isinstance(doc, dict) or "command" not in doc:
            continue
        m = doc.get("machine")
        if isinstance(m, dict):
            parts = [str(m[k]) for k in ("cpu", "processor", "machine") if m.get(k)][:1]
            parts += [f"{m['cpus']} CPUs"] if m.get("cpus") else []
            parts += [f"Python {m['python']}"] if m.get("python") else []
            m = ", ".join(parts)
        when = str(doc.get("created") or doc.get("date") or "")[:10]
        rel = path.relative_to(ROOT / "docs").as_posix()
        command = str(doc["command"]).replace("|", "\\|")
        lines.append(f"| [{rel}]({rel}) | `{command}` | {m or ''} | {when} |")
    return lines


def main(argv: list[str]) -> int:
    """Rewrite the page and the README's blocks, or with ``--check`` report them stale."""
    doc = json.loads(SOURCE.read_text())
    text = page(doc)
    readme = with_blocks(README.read_text(), readme_blocks(doc))
    if "--check" in argv:
        stale = [p.name for p, t in ((PAGE, text), (README, readme))
                 if not p.exists() or p.read_text() != t]
        if stale:
            print(f"{', '.join(stale)} not current: run python docs/make_results.py",
                  file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text)
    README.write_text(readme)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
