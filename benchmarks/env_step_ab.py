"""Single-env steps per second of three envs against CartPole, for comparing two checkouts.

    git worktree add /tmp/old <revision>
    PYTHONPATH=/tmp/old python benchmarks/env_step_ab.py old [--plant]
    PYTHONPATH=. python benchmarks/env_step_ab.py new [--plant]

Run the two alternately, each in a fresh process (its own CartPole baseline: discarded
warm-up, then the fastest of three), so that a change is read as a ratio against the same
machine's CartPole in the same process. Uses :func:`bench_envs.steps_per_second`: random
actions after 200 warm-up steps. Prints one line. ``--plant`` flies the same envs on a drawn
plant (sensor noise and delay, servo offsets and backlash) with a stuck actuator, the
quad-plane and the tiltrotor also in light turbulence.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_envs import steps_per_second  # noqa: E402

import tiltbench  # noqa: E402, F401  (registers the environments)

CASES = (("tiltbench/PVTOL-v0", {"action_mode": "actuator"}, 15000),
         ("tiltbench/QuadPlane-v0", {"action_mode": "pseudo", "allocator": "wls"}, 5000),
         ("tiltbench/Tiltrotor-v0", {"action_mode": "actuator"}, 5000))
_PLANT = {"plant": 1.0, "fault": {"actuator": 0, "kind": "stuck", "time": 0.5}}
_WIND = {"wind": {"mean": [3.0, 0.0, 0.0], "turbulence": "light"}}
PLANT_CASES = tuple((env_id, {**kw, **_PLANT, **({} if "PVTOL" in env_id else _WIND)}, n)
                    for env_id, kw, n in CASES)


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--plant"]
    label = args[0] if args else "this checkout"
    cases = PLANT_CASES if "--plant" in sys.argv else CASES
    cartpole = gym.make("CartPole-v1")
    steps_per_second(cartpole, 100000)  # discarded: the first seconds run slow here
    base = max(steps_per_second(cartpole, 15000) for _ in range(3))
    cells = []
    for env_id, kw, n in cases:
        rate = steps_per_second(gym.make(env_id, **kw), n)
        name = env_id.split("/")[1] + " " + kw["action_mode"] + (
            f" ({kw['allocator']})" if "allocator" in kw else "")
        cells.append(f"{name} {rate:,.0f} ({rate / base:.3f})")
    print(label, f"CartPole {base:,.0f} |", " | ".join(cells))


if __name__ == "__main__":
    main()
