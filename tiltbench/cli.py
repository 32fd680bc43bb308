"""The ``tiltbench`` command.

Each subcommand imports its layer when it runs, so ``tiltbench --help`` and ``tiltbench
vehicles`` start without loading torch, Stable-Baselines3 or matplotlib.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from typing import Any

from tiltbench import __version__
from tiltbench.envs import env_ids
from tiltbench.vehicles import available_vehicles


def _cmd_vehicles(args: argparse.Namespace) -> int:
    from tiltbench.vehicles import make_vehicle

    names = args.names or available_vehicles()
    for i, name in enumerate(names):
        if i:
            print()
        print(make_vehicle(name).describe())
    return 0


def _cmd_envs(args: argparse.Namespace) -> int:
    import gymnasium as gym

    print("building each environment (the first in a process compiles its step: seconds to "
          "a minute each)", file=sys.stderr, flush=True)
    for env_id in sorted(env_ids()):
        for mode in ("pseudo", "actuator"):
            env = gym.make(env_id, action_mode=mode)
            print(f"{env_id:<24} {'action_mode=' + mode:<20} "
                  f"{'action ' + str(env.action_space):<48} "
                  f"observation {env.observation_space.shape}".rstrip(), flush=True)
            env.close()
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import shlex

    from tiltbench.eval.bench import run_bench

    doc = run_bench(args.preset, vehicles=args.vehicles, allocators=args.allocators,
                    scenarios=args.scenarios, seeds=args.seeds, size=args.size, out=args.out,
                    jobs=args.jobs, progress=not args.quiet, plots=not args.no_plots,
                    command="tiltbench " + shlex.join(sys.argv[1:]) if args.argv is None
                    else "tiltbench " + shlex.join(args.argv), policies=args.policy,
                    backend=args.backend, address=args.address, fresh=args.fresh,
                    wind=args.wind)
    runs = doc["runs"]
    ok = sum(bool(r["metrics"].get("success")) for r in runs)
    where = f"results in {args.out}/results.json and {args.out}/report.md"
    if runs or "failures" not in doc:
        print(f"{len(runs)} runs ({ok} succeeded) in {doc['wall_s']:.0f} s; {where}")
    else:  # the failure matrix alone: its own flights
        print(f"failure matrix in {doc['wall_s']:.0f} s; {where}")
    for vehicle, study in doc.get("failures", {}).items():
        for key, label in (("summary", "hover"), ("summary_manoeuvre", study["manoeuvre"])):
            kept = ", ".join(f"{a} {s['feasible_kept']}/{s['feasible']}"
                             for a, s in study[key].items())
            print(f"  {vehicle:<10} {label:<12} feasible faults kept: {kept}")
    for r in runs:
        m = r["metrics"]
        print(f"  {r['vehicle']:<10} {r['allocator']:<13} {r['scenario']:<12} seed {r['seed']}"
              f"  {'ok  ' if m.get('success') else 'FAIL'}  "
              f"solve {m.get('solve_time_us_median', float('nan')):8.1f} µs"
              + (f"  error: {r['error']}" if r["error"] else ""))
    if "local_minima" in doc:
        lm = doc["local_minima"]
        print(f"  local minima: u0 within 10 % of best in "
              f"{100 * lm['fraction_within_10pct']:.1f} % of {lm['n_tests']} tests "
              f"({lm['n_feasible']} feasible: "
              f"{100 * lm['fraction_within_10pct_feasible']:.1f} %)")
    return 0


def _cmd_distill(args: argparse.Namespace) -> int:
    import time

    from tiltbench.executor import make_executor
    from tiltbench.training.distill import TrainConfig, distill

    t0 = time.perf_counter()
    cfg = TrainConfig(epochs=args.epochs, seed=args.seed,
                      hidden=tuple(int(h) for h in args.hidden.split(",")))
    with make_executor(args.backend, args.jobs, args.address) as ex:
        path = distill(args.vehicle, args.samples, args.rounds, args.out, seed=args.seed,
                       jobs=args.jobs, config=cfg, progress=not args.quiet, size=args.size,
                       executor=ex)
    print(f"model written to {path} in {time.perf_counter() - t0:.0f} s")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from tiltbench.training.sweep import run_sweep

    doc = run_sweep(args.grid, args.out, backend=args.backend, jobs=args.jobs,
                    address=args.address, progress=not args.quiet, fresh=args.fresh)
    failed = [c for c in doc["cells"] if c["error"]]
    print(f"{len(doc['cells'])} cells ({doc['trained']} trained now, {len(failed)} failed) in "
          f"{doc['wall_s']:.0f} s; report in {args.out}/report.md")
    for c in doc["cells"]:
        print(f"  {c['cell']:<60} " + (f"error: {c['error']}" if c["error"] else
              f"return {c['agent_mean_return']:10.4g}  tracking {c['agent_tracking_mse']:.4g}"))
    return 1 if failed else 0


def _executor_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", default="local", choices=["local", "ray"],
                   help="local: local processes; ray: Ray tasks (pip install "
                   "'tiltbench[cluster]')")
    p.add_argument("--address", default=None,
                   help="Ray cluster to join, host:port of its head (default RAY_ADDRESS; "
                   "neither: a private Ray instance with --jobs CPUs)")
    p.add_argument("--jobs", type=_positive_int, default=min(2, os.cpu_count() or 1),
                   help="local worker processes, or the CPUs of a private Ray instance")


def _cmd_export_c(args: argparse.Namespace) -> int:
    from tiltbench.allocators import make_allocator
    from tiltbench.allocators.export_c import export_wls_c
    from tiltbench.allocators.export_c_neural import export_neural_c
    from tiltbench.vehicles import make_vehicle

    export = export_wls_c if args.allocator == "wls" else export_neural_c
    name = args.name or f"tb_{args.allocator}"
    header, source = export(make_allocator(args.allocator, make_vehicle(args.vehicle)),
                            args.out, name)
    print(f"wrote {header} and {source}")
    return 0


def _randomise_options(args: argparse.Namespace) -> dict[str, Any] | None:
    """The domain-randomisation options given on the command line (None: none)."""
    given = {key: getattr(args, key) for key in ("randomise_plant", "plant_pool",
                                                 "randomise_wind", "randomise_turbulence")
             if getattr(args, key) is not None}
    return given or None


def _cmd_train(args: argparse.Namespace) -> int:
    from tiltbench.training.sb3 import train

    doc = train(args.env, args.algo, args.action_mode, allocator=args.allocator,
                timesteps=args.timesteps, n_envs=args.n_envs, seed=args.seed,
                config=args.config, out=args.out, resume=args.resume,
                progress=not args.quiet, vec_env=args.vec_env, smoothness=args.smoothness,
                randomise=_randomise_options(args), eval_plants=args.eval_plants)
    print(f"{doc['algo']} on {doc['env_id']} ({doc['action_mode']}): {doc['timesteps']} steps "
          f"in {doc['train_seconds']:.0f} s; results in {args.resume or args.out}")
    for who in ("agent", "random", "classical"):
        m = doc[who]
        print(f"  {who:<9} return {m['mean_return']:12.1f}  tracking MSE "
              f"{m['tracking_mse']:10.3f}  cross-coupling MSE {m['cross_coupling_mse']:10.4f}"
              f"  terminated {m['terminated']}")
    return 0


def _int_at_least(low: int):
    """An argparse type: an integer of at least ``low`` (others refused before any work)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"need at least {low}, got {value}")
        return value

    return parse


def _weights(text: str) -> tuple[float, float]:
    """An argparse type: two non-negative numbers ``a,b``."""
    try:
        a, b = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers LT,LS, got {text!r}") from None
    if not (a >= 0 and b >= 0) or not math.isfinite(a + b):
        raise argparse.ArgumentTypeError(f"need two non-negative numbers, got {text!r}")
    return a, b


_positive_int = _int_at_least(1)
_count = _int_at_least(0)


def _non_negative(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"need a finite number >= 0, got {text!r}")
    return value


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default where it has one (the config supplies the others)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is argparse.SUPPRESS:
            return action.help or ""
        return super()._get_help_string(action)


def _vehicles_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("names", nargs="*", help="vehicles to show (default: all)")
    p.set_defaults(func=_cmd_vehicles)


def _envs_args(p: argparse.ArgumentParser) -> None:
    p.set_defaults(func=_cmd_envs)


def _bench_args(p: argparse.ArgumentParser) -> None:
    from tiltbench.eval.bench import PRESETS
    from tiltbench.eval.runs import WINDS

    p.description = "Presets: " + "; ".join(f"{k}: {v.description}" for k, v in PRESETS.items())
    p.add_argument("--preset", default="all", choices=sorted(PRESETS))
    p.add_argument("--vehicles", nargs="+", help="only these vehicles")
    p.add_argument("--allocators", nargs="+",
                   help="these allocators (registry names or variants such as wls_identity, "
                   "wls_local_10, gi) instead of the preset's")
    p.add_argument("--scenarios", nargs="+", help="these scenarios instead of the preset's")
    p.add_argument("--seeds", type=_positive_int, default=1,
                   help="seeds 0..N-1 (seed 0 the design model, others a drawn plant: "
                   "other parameters, sensor noise and delay, servo offsets, randomised "
                   "actuators)")
    p.add_argument("--size", default="full", choices=["full", "tiny"],
                   help="tiny: a few seconds of each scenario (a quick check)")
    p.add_argument("--wind", default="calm", choices=list(WINDS),
                   help="fly every run in this wind: a mean wind and Dryden turbulence of "
                   "MIL-HDBK-1797's level (W20 7.7, 15.4, 23.2 m/s; the aircraft that fly in "
                   "the air: quad-plane, tiltrotor, quadrotor) (default: %(default)s)")
    p.add_argument("--out", default="bench-results", help="output folder")
    _executor_args(p)
    p.add_argument("--fresh", action="store_true", help="discard the finished runs an "
                   "interrupted benchmark left in --out instead of resuming")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--policy", nargs="+", help="trained policy folders (tiltbench train --out) "
                   "to measure on their vehicle's scenarios")
    p.set_defaults(func=_cmd_bench, argv=None)


def _distill_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vehicle", required=True, choices=available_vehicles())
    p.add_argument("--samples", type=_positive_int, default=20000, help="teacher-labelled samples")
    p.add_argument("--rounds", type=_count, default=1, help="DAgger rounds after the first fit")
    p.add_argument("--out", default="distilled", help="output folder (tiltbench/data "
                   "rebuilds the shipped model)")
    _executor_args(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=_positive_int, default=200, help="epoch cap (early stopping)")
    p.add_argument("--hidden", default="128,128", help="hidden layer widths")
    p.add_argument("--size", default="full", choices=["full", "tiny"],
                   help="scenario size of the DAgger flights")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_cmd_distill)


def _export_c_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vehicle", required=True, choices=available_vehicles())
    p.add_argument("--allocator", default="wls", choices=["wls", "neural"],
                   help="which allocator (default: wls; neural needs a shipped or given model)")
    p.add_argument("--out", default="export", help="output folder (default: export)")
    p.add_argument("--name", default=None,
                   help="C function name (default: tb_wls / tb_neural)")
    p.set_defaults(func=_cmd_export_c)


def _train_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--env", default="tiltbench/PVTOL-v0", choices=sorted(env_ids()),
                   help="environment id")
    p.add_argument("--algo", default="ppo", choices=["ppo", "sac", "td3"],
                   help="Stable-Baselines3 algorithm")
    p.add_argument("--action-mode", default="pseudo", choices=["pseudo", "actuator", "residual"],
                   help="pseudo: pseudo-controls through the allocator; actuator: raw commands; "
                   "residual: a bounded correction of the classical loop (its zero action "
                   "flies the classical loop)")
    from tiltbench.training.config import describe_default

    ids = sorted(env_ids())
    p.add_argument("--allocator", help="allocator of the pseudo mode (default, from the "
                   "config: " + describe_default("env_kwargs", "allocator", ids, ("pseudo",))
                   + ")")
    p.add_argument("--timesteps", type=_positive_int, help="environment steps (default, from "
                   "the config: " + describe_default("train", "timesteps", ids) + ")")
    p.add_argument("--n-envs", type=_positive_int, help="training environments, the batch "
                   "(default, from the config: " + describe_default("train", "n_envs", ids)
                   + ")")
    p.add_argument("--vec-env", choices=["batched", "dummy", "subproc"],
                   help="batched: one process over the batched core (config: batched); "
                   "dummy/subproc: SB3's VecEnvs over single environments")
    p.add_argument("--smoothness", type=_weights, metavar="LT,LS",
                   help="CAPS smoothness regularisation of the policy: temporal and spatial "
                   "weights, e.g. 1,0.5 (PPO, SAC, TD3; default off)")
    p.add_argument("--randomise-plant", type=_non_negative, metavar="SPREAD",
                   help="domain randomisation: a plant drawn per episode from the vehicle's "
                   "PlantProfile at this spread (1: typical), from a pool seeded by --seed; "
                   "steps single environments (tiltbench/envs/randomise.py)")
    p.add_argument("--eval-plants", type=_count, metavar="N",
                   help="also evaluate the agent and the classical loop on the benchmark's "
                   "drawn plants of seeds 1..N at every evaluation (evaluations.json "
                   "'plants'; default 0)")
    p.add_argument("--plant-pool", type=_positive_int, metavar="N",
                   help="distinct plants of that pool (default 16)")
    p.add_argument("--randomise-wind", type=_non_negative, metavar="M_S",
                   help="largest steady horizontal wind of an episode [m/s]")
    p.add_argument("--randomise-turbulence", type=_non_negative, metavar="W20",
                   help="largest Dryden W20 of an episode [m/s] (light: 7.7)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of SB3 and the training environments")
    p.add_argument("--config", help="YAML file overriding the packaged defaults")
    p.add_argument("--out", default="runs/agent", help="output folder")
    p.add_argument("--resume", help="continue the run in this folder from its last checkpoint")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_train)


def _sweep_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("grid", help="the sweep YAML file")
    p.add_argument("--out", default="sweeps/sweep", help="output folder")
    _executor_args(p)
    p.add_argument("--fresh", action="store_true",
                   help="train every cell again (default: only those not finished in --out)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


_COMMANDS: dict[str, tuple[dict[str, Any], Callable[[argparse.ArgumentParser], None]]] = {
    "vehicles": ({"help": "list each vehicle model's actuators, limits and pseudo-controls"},
                 _vehicles_args),
    "envs": ({"help": "list the registered Gymnasium environments and their spaces"},
             _envs_args),
    "bench": ({"help": "run the benchmark: allocators x vehicles x scenarios, written as "
               "results.json, report.md and PNG plots"}, _bench_args),
    "distill": ({"help": "train the neural allocator from SQP solutions (label, train, "
                 "DAgger, export)"}, _distill_args),
    "export-c": ({"help": "write a vehicle's wls or neural allocator (network and demand "
                  "projection) as dependency-free C (a header and a source: fixed sizes, "
                  "no allocation)"}, _export_c_args),
    "train": ({"help": "train a Stable-Baselines3 agent on an environment and compare it "
               "with a random policy and the classical baseline",
               "formatter_class": _DefaultsFormatter,
               "description": "Defaults not shown here come from the packaged config "
               "tiltbench/training/configs/sb3.yaml (per algorithm, env and action mode): "
               "PPO steps 64 environments of the batched VecEnv."}, _train_args),
    "sweep": ({"help": "train one SB3 agent per cell of a YAML grid (env, action mode, "
               "allocator, algorithm, hyperparameters, seeds), one report",
               "description": "See tiltbench/training/sweep.py for the grid format; each "
               "cell's folder is what tiltbench train writes."}, _sweep_args),
}
"""Each command: the keywords of its ``add_parser`` (help, description) and the function
that adds its arguments (run only for the command invoked: ``bench`` and ``train`` load
the vehicle profiles for their choices, which ``tiltbench --help`` does not need)."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``tiltbench`` command.

    Args:
        command: Add the arguments of this command only (the others are listed with their
            help, their arguments left out; ``""``: no command's); None: every command's.
    """
    parser = argparse.ArgumentParser(
        prog="tiltbench",
        description="Control allocation for over-actuated tilt-rotor aircraft: vehicle models, "
        "allocators and their evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"tiltbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (keywords, add_arguments) in _COMMANDS.items():
        p = sub.add_parser(name, **keywords)
        if command is None or name == command:
            add_arguments(p)
    return parser


def _command(argv: list[str]) -> str | None:
    """The command an argument list invokes (its first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tiltbench`` console script."""
    words = sys.argv[1:] if argv is None else list(argv)
    command = _command(words)
    parser = build_parser(command if command in _COMMANDS else "")
    args = parser.parse_args(words)
    if argv is not None and hasattr(args, "argv"):
        args.argv = list(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f"tiltbench: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        extra = _EXTRAS.get((exc.name or "").split(".")[0])
        if extra is None:
            raise
        print(f"tiltbench: error: `tiltbench {args.command}` needs {exc.name}, which the core "
              f"install leaves out: pip install 'tiltbench[{extra}]' (torch: install the CPU "
              "wheel first, see the README)", file=sys.stderr)
        return 2


_EXTRAS = {"torch": "neural", "stable_baselines3": "rl", "tensorboard": "rl",
           "onnx": "onnx", "onnxruntime": "onnx", "onnxscript": "onnx", "ray": "cluster"}
"""Optional modules and the extra that installs each (pyproject.toml)."""


if __name__ == "__main__":
    raise SystemExit(main())
