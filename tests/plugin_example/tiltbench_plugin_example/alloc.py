"""A plugin allocator: the unweighted pseudo-inverse of the linearised problem, clipped."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from tiltbench.allocators import Allocator
from tiltbench.allocators.problem import Problem


class ClippedPIU(Allocator):
    """``u = clip(u0 + B⁺ (target − f0))``: registered by the entry point, not by tiltbench."""

    name: ClassVar[str] = "clipped_piu"

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        b = self._jacobian(p) * (p.health * p.free)[None, :]
        du = np.linalg.pinv(b) @ (p.target - p.f0)
        return np.clip(p.u0 + du, p.lower, p.upper), 1, "optimal", "pseudo-inverse, clipped"
