"""TOP's initial guess ("guide"): the dt chunk the supervised term pulls towards and, for a
guided TOP, the chunk its action is a residual over.

- ``original``: dt = 0.01 for every entry (the paper's initial guess: the original timing). The
  action is absolute: a in [-1, 1]^N -> dt = 0.01 + 0.045 (a + 1), the guess is a = -1.
- ``speed_limit:<V>``: the speed-limit re-timer's chunk (:class:`top_core.retiming.retimers.SpeedLimit`,
  look-ahead ``GUIDE_LOOKAHEAD``), a guess that already stands on most clips. The action is a
  log-residual: dt = clip(g * 10^a, 0.01, 0.1), so a = 0 is the guess, and the guess chunk (as
  absolute actions) is part of the observation.

The batched version here (training, one chunk per env) computes exactly what the node's
``SpeedLimit.chunk`` computes for its one buffer (a test checks it).
"""

from __future__ import annotations

import numpy as np

from top_core.errors import ConfigError
from top_core.retiming import DT_MAX, DT_MIN, FRAME_PERIOD
from top_core.retiming.retimers import speed_limit_dt, window_frames

GUIDE_LOOKAHEAD = 0.3  # s of source time, the speed-limit baseline's look-ahead


def parse_guide(text: str) -> float | None:
    """None for ``original``, V for ``speed_limit:<V>``."""
    if text == "original":
        return None
    if text.startswith("speed_limit:"):
        try:
            v = float(text.split(":", 1)[1])
        except ValueError:
            v = float("nan")
        if 1e-3 <= v <= 100.0:
            return v
    raise ConfigError(f"guide {text!r} is not one of ['original', 'speed_limit:<V rad/s in [0.001, 100]>']")


def guess_action(guide: str) -> float:
    """The action of the initial guess: -1 (absolute dt 0.01) or 0 (the guide itself)."""
    return -1.0 if parse_guide(guide) is None else 0.0


def residual_to_dt(a: np.ndarray, guide_chunk: np.ndarray) -> np.ndarray:
    return np.clip(guide_chunk * np.power(10.0, np.clip(a, -1.0, 1.0)), DT_MIN, DT_MAX)


class BatchSpeedLimitGuide:
    """Speed-limit chunks for a batch of playheads on a MotionLibrary's clips."""

    def __init__(
        self, motions, max_speed: float, horizon: int, control_period: float, lookahead: float = GUIDE_LOOKAHEAD
    ):
        self.horizon, self.control_period = horizon, control_period
        self.offsets, self.lengths = np.asarray(motions.offsets), np.asarray(motions.lengths)
        per_frame = speed_limit_dt(motions.velocities, max_speed)
        width = window_frames(lookahead)
        # table[f]: the largest required dt from frame f to f + width, within f's clip
        self.table = np.empty_like(per_frame)
        for o, n in zip(self.offsets, self.lengths, strict=True):
            idx = np.minimum(np.arange(n)[:, None] + np.arange(width + 1)[None, :], n - 1)
            self.table[o : o + n] = per_frame[o : o + n][idx].max(axis=1)

    def chunk(self, clips: np.ndarray, playhead: np.ndarray) -> np.ndarray:
        s = np.asarray(playhead, dtype=np.float64).copy()
        last = self.lengths[clips] - 1
        out = np.empty((len(s), self.horizon))
        for j in range(self.horizon):
            i0 = np.minimum(np.floor(s / FRAME_PERIOD + 1e-9).astype(np.int64), last)
            out[:, j] = np.clip(self.table[self.offsets[clips] + i0], DT_MIN, DT_MAX)
            s = s + self.control_period * FRAME_PERIOD / out[:, j]
        return out
