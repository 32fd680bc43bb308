"""Write your own allocator: a damped pseudo-inverse, registered and benchmarked.

    python examples/own_allocator.py

Subclass :class:`~tiltbench.allocators.Allocator`, implement ``_solve`` on the validated
problem, decorate with ``@register``: the base class enforces the contract (bounds, achieved
pseudo-control through the nonlinear model, an honest status) and the allocator works in
``make_allocator``, the environments and the benchmark like the built-in ones.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tiltbench.allocators import Allocator, make_allocator, register
from tiltbench.allocators.problem import Problem, as_number
from tiltbench.eval.runs import RunSpec, execute_run
from tiltbench.vehicles import make_vehicle


@register
class DampedPinv(Allocator):
    """``du = Bᵀ (B Bᵀ + λ I)⁻¹ (target − f0)``, clipped to the bounds (λ: option ``damping``)."""

    name: ClassVar[str] = "damped_pinv"
    OPTIONS: ClassVar[dict[str, Any]] = {"damping": 1e-3}

    def _setup(self) -> None:
        self.damping = as_number("damping", self.options["damping"], low=0.0)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        b = self._jacobian(p) * (p.health * p.free)[None, :]
        gram = b @ b.T + self.damping * np.eye(b.shape[0])
        du = b.T @ np.linalg.solve(gram, p.target - p.f0)
        return np.clip(p.u0 + du, p.lower, p.upper), 1, "optimal", "damped pseudo-inverse"


def main() -> None:
    """Run the example (see the module docstring)."""
    veh = make_vehicle("pvtol")
    res = make_allocator("damped_pinv", veh, damping=1e-4).allocate(np.array([0.02, -0.01]))
    print(f"one demand: status {res.status}, residual {np.abs(res.residual).max():.2e}")
    run = execute_run(RunSpec("pvtol", "damped_pinv", "pitch_steps", size="tiny"))
    m = run["metrics"]
    print(f"benchmark run: success {m['success']}, tracking MSE {m['tracking_mse']}, "
          f"cross-coupling MSE {m['cross_coupling_mse']}")


if __name__ == "__main__":
    main()
