"""Quick start: environments, allocators, and the residual action mode.

Make an environment, step it, swap its allocator, compare two allocators on one demand, and
fly the classical loop with a correction on top (the residual action mode).
"""

import gymnasium as gym

import tiltbench  # noqa: F401  (registers the tiltbench/… environment ids)
from tiltbench.allocators import make_allocator
from tiltbench.vehicles import make_vehicle

env = gym.make("tiltbench/QuadPlane-v0", allocator="wls")  # actions: INDI accelerations
obs, info = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
env = gym.make("tiltbench/QuadPlane-v0", allocator="sqp")  # the same task, another allocator

veh = make_vehicle("quadplane")
x0, u0 = veh.trim()
v = veh.pseudo_control(x0, u0) + [1.0, 0.0, -2.0, 0.0, 3.0, 0.0]  # m/s², rad/s² more
for name in ("wls", "sqp"):
    res = make_allocator(name, veh).allocate(v, u0=u0, x=x0)
    print(f"{name}: {res.status}, residual {abs(res.residual).max():.3g}, "
          f"{res.solve_time * 1e6:.0f} µs")

# residual mode: INDI + wls fly; the action adds up to 10 % of the pseudo-control scale
env = gym.make("tiltbench/QuadPlane-v0", action_mode="residual", residual_scale=0.1)
obs, info = env.reset(seed=0)
total = 0.0
for _ in range(50):
    obs, reward, terminated, truncated, info = env.step(0 * env.action_space.sample())
    total += reward
print(f"residual mode, zero correction (the classical loop): return {total:.2f} over 50 steps")
