"""The ``tiltbench`` command."""

from __future__ import annotations

import argparse
import sys

from tiltbench import __version__


def _cmd_vehicles(args: argparse.Namespace) -> int:
    from tiltbench.vehicles import available_vehicles, make_vehicle

    names = args.names or available_vehicles()
    for i, name in enumerate(names):
        if i:
            print()
        print(make_vehicle(name).describe())
    return 0


def _cmd_envs(args: argparse.Namespace) -> int:
    import gymnasium as gym

    from tiltbench.envs import ENV_IDS

    for env_id in ENV_IDS:
        for mode in ("pseudo", "actuator"):
            env = gym.make(env_id, action_mode=mode)
            print(f"{env_id}  action_mode={mode:<8}  action {env.action_space}  "
                  f"observation {env.observation_space.shape}")
            env.close()
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``tiltbench`` command."""
    parser = argparse.ArgumentParser(
        prog="tiltbench",
        description="Control allocation for over-actuated tilt-rotor aircraft: vehicle models, "
        "allocators and their evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"tiltbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("vehicles", help="list each vehicle model's actuators, limits and "
                       "pseudo-controls")
    p.add_argument("names", nargs="*", help="vehicles to show (default: all)")
    p.set_defaults(func=_cmd_vehicles)
    p = sub.add_parser("envs", help="list the registered Gymnasium environments and their spaces")
    p.set_defaults(func=_cmd_envs)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tiltbench`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f"tiltbench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
