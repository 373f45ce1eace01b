"""The frames of one clip under construction, and the position grid they are stored on.

Positions are stored on a grid of ``POSITION_QUANTUM`` rad (7.6e-6 rad, far below any
encoder) and velocities are the exact central difference of the stored positions: both stay
exactly representable with few mantissa bits, which is what lets the bags compress.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from top_core.errors import ConfigError
from top_motion.clip import DT
from top_motion.generator.profiles import MIN_JERK_PEAK, min_jerk, sudden_stop_profile

POSITION_QUANTUM = 2.0**-17  # rad


class Reject(Exception):
    """This attempt cannot be completed (unreachable target, limits, collision): draw again."""


class Track:
    """Frames of one clip, appended segment by segment; every segment starts where the last ended."""

    def __init__(
        self, q0: np.ndarray, target_duration: float, max_frames: int, check: Callable[[np.ndarray], None] | None = None
    ):
        self.check = check
        self.chunks = [q0[None, :].copy()]
        self.q = q0.copy()
        self.n = 1
        self.target = target_duration
        self.max_frames = max_frames

    @property
    def time(self) -> float:
        return (self.n - 1) * DT

    def remaining(self) -> float:
        return self.target - self.time

    def append(self, frames: np.ndarray) -> None:
        if len(frames) == 0:
            return
        if self.n + len(frames) > self.max_frames:
            raise Reject(f"clip longer than {self.max_frames} frames")
        if self.check is not None:  # fail fast: a rejected attempt stops at its first bad segment
            self.check(frames)
        self.chunks.append(frames)
        self.n += len(frames)
        self.q = frames[-1].copy()

    def move(
        self,
        q: np.ndarray,
        speed: float,
        *,
        min_time: float = 0.3,
        profile: str = "min_jerk",
        accel: float = 0.3,
        decel: float = 0.1,
    ) -> None:
        """Point-to-point joint move whose fastest joint peaks at ``speed`` rad/s."""
        dq = q - self.q
        dist = float(np.max(np.abs(dq)))
        if profile == "min_jerk":
            duration = max(min_time, MIN_JERK_PEAK * dist / speed)
            n = max(1, math.ceil(duration / DT))
            s = min_jerk(np.arange(1, n + 1) / n)
        else:
            peak = 1.0 / (1.0 - 0.5 * accel - 0.5 * decel)
            duration = max(min_time, peak * dist / speed)
            n = max(2, math.ceil(duration / DT))
            # NOTE: keep the stop at least 6 frames long, so that it is abrupt but not a step.
            s = sudden_stop_profile(n, accel, max(decel, 6.0 / n))
        self.append(self.q + s[:, None] * dq)

    def hold(self, duration: float) -> None:
        n = int(round(duration / DT))
        self.append(np.repeat(self.q[None, :], n, axis=0))

    def array(self) -> np.ndarray:
        return np.vstack(self.chunks)


def quantize(positions: np.ndarray, quantum: float = POSITION_QUANTUM) -> tuple[np.ndarray, np.ndarray]:
    """Positions on the ``quantum`` grid and their exact central-difference velocities.

    NOTE: computed on integers so that velocity = (k[i+1] - k[i-1]) * quantum / (2 DT) is exact
    (1 / (2 DT) = 50 is an integer); ``np.gradient`` of the returned positions agrees to 1 ulp.
    """
    k = np.round(np.asarray(positions, dtype=np.float64) / quantum).astype(np.int64)
    inv2dt = round(0.5 / DT)
    if abs(inv2dt - 0.5 / DT) > 1e-9:
        raise ConfigError(f"DT={DT}: 1/(2 DT) must be an integer for exact velocities")
    v = np.empty(k.shape, dtype=np.int64)
    v[1:-1] = (k[2:] - k[:-2]) * inv2dt
    v[0] = (k[1] - k[0]) * 2 * inv2dt
    v[-1] = (k[-1] - k[-2]) * 2 * inv2dt
    return k.astype(np.float64) * quantum, v.astype(np.float64) * quantum
