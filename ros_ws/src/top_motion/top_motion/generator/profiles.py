"""Time profiles shared by the motion sets: minimum-jerk progress, the sudden stop, and the
envelope that fades an oscillation in and out."""

from __future__ import annotations

import numpy as np


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress s(tau) on [0, 1], zero velocity and acceleration at both ends."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


MIN_JERK_PEAK = 1.875  # max ds/dtau of min_jerk


def sudden_stop_profile(n: int, accel: float, decel: float) -> np.ndarray:
    """Progress s at frames 1..n of a move that accelerates over ``accel`` and stops within
    ``decel`` (fractions of the move): a cruise then an abrupt but smooth stop."""
    tau = np.arange(1, n + 1) / n
    up = min_jerk(np.clip(tau / accel, 0.0, 1.0))
    down = min_jerk(np.clip((1.0 - tau) / decel, 0.0, 1.0))
    v = up * down
    s = np.cumsum(v)
    return s / s[-1]


def envelope(n: int, ramp_in: int, ramp_out: int) -> np.ndarray:
    """Weights of ``n`` frames: 0 at the first frame, rising (min-jerk) to 1 over ``ramp_in``
    frames and falling back to 0 at the last frame over ``ramp_out`` frames (0: no ramp)."""
    t = np.arange(n)
    e = np.ones(n)
    if ramp_in > 0:
        e = np.minimum(e, min_jerk(np.clip(t / ramp_in, 0.0, 1.0)))
    if ramp_out > 0:
        e = np.minimum(e, min_jerk(np.clip((n - 1 - t) / ramp_out, 0.0, 1.0)))
    return e
