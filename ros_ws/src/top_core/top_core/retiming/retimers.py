"""Model-based and heuristic re-timers: the baselines a learned time optimizer must beat.

Each re-timer predicts, like TOP, a chunk of dt for the next ``horizon`` control ticks from the
reference alone (no robot state), and the time optimizer blends the chunks exactly as it blends
TOP's (``ChunkBlender``), so the output is smoothed the same way.

- ``SpeedLimit(V)``: no upper-body joint of the reference moves faster than V rad/s at execution
  speed within a look-ahead window: dt = 0.01 * max(1, v_max / V), v_max the largest joint speed
  (at the original timing) over the window.
- ``ZmpPreview(margin)``: the TOPP-ZMP idea on a look-ahead window. The whole-body ZMP of the
  reference with the legs at the stance (``top_core.centroidal``) moves with the playback rate r
  as c_xy + r^2 D; each frame allows the largest r that keeps ``margin`` (m) to the support
  polygon, and the window the smallest of those: dt = 0.01 / min(1, r). A pose whose static ZMP
  (its CoM) is already within the margin gets the slowest dt.

Both look ahead in source time from where the playhead will be at each tick of the chunk (the
playhead advanced at the dt chosen for the earlier ticks).
"""

from __future__ import annotations

import math

import numpy as np

from top_core.config import check_range
from top_core.errors import ConfigError
from top_core.retiming.playhead import DT_MAX, DT_MIN, FRAME_PERIOD, ReferenceBuffer

RETIMER_MODES = ("speed_limit", "zmp_preview")


def window_frames(lookahead: float, frame_period: float = FRAME_PERIOD) -> int:
    """Frames after the playhead's frame that a look-ahead window spans: the frame at or before
    the playhead and the next ``window_frames`` cover [t, t + lookahead] wherever t lies."""
    return int(round(lookahead / frame_period)) + 1


def speed_limit_dt(velocities: np.ndarray, max_speed: float) -> np.ndarray:
    """Required dt per frame (rows of ``velocities``, rad/s at the original timing) so that no
    joint exceeds ``max_speed``: 0.01 * max(1, max_j |v_j| / V)."""
    v = np.abs(np.asarray(velocities, dtype=np.float64))
    vmax = v.max(axis=-1) if v.shape[-1] else np.zeros(v.shape[:-1])
    return FRAME_PERIOD * np.maximum(1.0, vmax / max_speed)


class FrameDtRetimer:
    """Base: a required dt per source frame, maximised over a look-ahead window per chunk tick."""

    def __init__(self, horizon: int = 10, control_period: float = 0.02, lookahead: float = 0.3):
        check_range("lookahead", lookahead, 0.0, 5.0)
        if not (1 <= horizon <= 100):
            raise ConfigError(f"chunk horizon={horizon} must be in [1, 100]")
        self.horizon = horizon
        self.control_period = control_period
        self.lookahead = lookahead
        self._buffer: ReferenceBuffer | None = None
        self._frame_dt: list[float] = []  # required dt of frames _cache_start, _cache_start + 1, ...
        self._cache_start = 0

    def frame_dt(self, buffer: ReferenceBuffer, i: int) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _frames_dt(self, buffer: ReferenceBuffer, first: int, stop: int) -> np.ndarray:
        """Required dt of frames ``first`` .. ``stop - 1`` (cached per buffer; the playhead never
        goes back, so frames before ``first`` leave the cache: it stays as short as the look-ahead)."""
        if buffer is not self._buffer or first < self._cache_start:
            self._buffer, self._frame_dt, self._cache_start = buffer, [], first
        if first > self._cache_start:
            del self._frame_dt[: first - self._cache_start]
            self._cache_start = first
        n = len(buffer)
        stop = min(stop, n)
        # the newest frame of a live buffer is provisional (its successor may change it)
        done = min(stop, n if buffer.final else max(n - 1, 0))
        while self._cache_start + len(self._frame_dt) < done:
            self._frame_dt.append(self.frame_dt(buffer, self._cache_start + len(self._frame_dt)))
        have = self._frame_dt[first - self._cache_start : stop - self._cache_start]
        tail = [self.frame_dt(buffer, i) for i in range(first + len(have), stop)]
        return np.asarray(have + tail)

    def chunk(self, buffer: ReferenceBuffer, playhead_time: float) -> np.ndarray:
        n = len(buffer)
        if n == 0:
            return np.full(self.horizon, DT_MIN)
        fp = buffer.frame_period
        width = window_frames(self.lookahead, fp)
        first = min(int(math.floor(playhead_time / fp + 1e-9)), n - 1)
        # the chunk's playhead moves at most control_period / DT_MIN frames a tick
        reach = first + int(math.ceil(self.horizon * self.control_period / DT_MIN)) + width + 2
        per_frame = self._frames_dt(buffer, first, reach)
        out = np.empty(self.horizon)
        s = playhead_time
        for j in range(self.horizon):
            i0 = min(int(math.floor(s / fp + 1e-9)), n - 1)
            lo, hi = i0 - first, min(i0 + width, n - 1) + 1 - first
            out[j] = float(np.clip(per_frame[lo:hi].max(), DT_MIN, DT_MAX))
            s += self.control_period * fp / out[j]
        return out

    def predict(self, context: dict) -> np.ndarray:
        """The time optimizer's dt source: ``context["playhead"]`` is the current Playhead."""
        ph = context["playhead"]
        return self.chunk(ph.buffer, ph.time)


class SpeedLimit(FrameDtRetimer):
    def __init__(self, max_speed: float, horizon: int = 10, control_period: float = 0.02, lookahead: float = 0.3):
        check_range("speed_limit", max_speed, 1e-3, 100.0)
        super().__init__(horizon, control_period, lookahead)
        self.max_speed = max_speed

    def frame_dt(self, buffer: ReferenceBuffer, i: int) -> float:
        return float(speed_limit_dt(buffer.velocities[i][None], self.max_speed)[0])


class ZmpPreview(FrameDtRetimer):
    def __init__(
        self, model, margin: float = 0.02, horizon: int = 10, control_period: float = 0.02, lookahead: float = 0.3
    ):
        """``model``: a :class:`top_core.centroidal.CentroidalModel` of the robot."""
        check_range("zmp_margin", margin, 0.0, 0.2)
        super().__init__(horizon, control_period, lookahead)
        self.model = model
        self.margin = margin

    def frame_dt(self, buffer: ReferenceBuffer, i: int) -> float:
        n, fp = len(buffer), buffer.frame_period
        v = buffer.velocities
        lo, hi = max(i - 1, 0), min(i + 1, n - 1)
        acc = (v[hi] - v[lo]) / (fp * (hi - lo)) if hi > lo else np.zeros_like(v[i])
        r2 = self.model.max_rate_squared(self.model.sample(buffer.positions[i], v[i], acc), self.margin)
        if r2 <= 0.0:
            return DT_MAX
        return FRAME_PERIOD / min(1.0, math.sqrt(r2))


def make_retimer(
    mode: str,
    robot=None,
    *,
    horizon: int = 10,
    control_period: float = 0.02,
    speed_limit: float = 1.0,
    lookahead: float = 0.3,
    zmp_margin: float = 0.02,
) -> FrameDtRetimer:
    """The re-timer of a time-optimizer ``mode`` (one of RETIMER_MODES)."""
    if mode == "speed_limit":
        return SpeedLimit(speed_limit, horizon, control_period, lookahead)
    if mode == "zmp_preview":
        if robot is None:
            raise ConfigError("zmp_preview needs the robot description (for its centroidal model)")
        from top_core.centroidal import CentroidalModel

        return ZmpPreview(CentroidalModel(robot), zmp_margin, horizon, control_period, lookahead)
    raise ConfigError(f"re-timer mode {mode!r} is not one of {list(RETIMER_MODES)}")
