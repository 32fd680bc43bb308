"""Step-response figures: overshoot and settling time (the specifications of seed 000 Table 2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepResponse:
    """Figures of one step.

    Attributes:
        overshoot: Peak beyond the new value, as a fraction of the step size.
        settling_time: Time after the step from which the response stays within the band [s]
            (``inf`` if it never settles before the next step).
    """

    overshoot: float
    settling_time: float


def step_response(t: np.ndarray, y: np.ndarray, t_step: float, y_from: float, y_to: float,
                  t_end: float, band: float = 0.02) -> StepResponse:
    """Overshoot and settling time of ``y`` for a reference step at ``t_step``.

    Args:
        t: Sample times [s], ``(N,)``.
        y: Response, ``(N,)``.
        t_step: Time of the step [s].
        y_from: Value before the step.
        y_to: Value after the step.
        t_end: End of the window (the next step or the end of the run) [s].
        band: Settling band as a fraction of the step size (2 % by default).

    Raises:
        ValueError: for a zero-size step or an empty window.
    """
    size = y_to - y_from
    if size == 0:
        raise ValueError("y_from, y_to: the step has zero size")
    sel = (t >= t_step) & (t < t_end)
    if not np.any(sel):
        raise ValueError("t_step, t_end: no samples in the window")
    ts, ys = t[sel], (y[sel] - y_from) / size  # normalised: 0 → 1
    overshoot = max(float(ys.max()) - 1.0, 0.0)
    outside = np.abs(ys - 1.0) > band
    if not outside.any():
        settling = 0.0
    elif outside[-1]:
        settling = float("inf")
    else:
        last = np.flatnonzero(outside)[-1]
        settling = float(ts[last + 1] - t_step)
    return StepResponse(overshoot, settling)
