"""Re-timing of a reference motion: the playhead, linear interpolation, and dt-chunk blending.

Terms (the paper's "Time Optimization Policy"):
- Source frames are ``frame_period`` = 0.01 s apart (the original timing).
- dt is the execution time allotted to one source interval: dt = 0.01 s plays at the original
  speed, dt = 0.05 s five times slower. TOP limits dt to [DT_MIN, DT_MAX] = [0.01, 0.1] s.
- Each control tick (``control_period``, 0.02 s) advances the playhead in source time by
  control_period * frame_period / dt. The target is the linear interpolation of the two
  neighbouring source frames; velocities are the source velocities scaled by frame_period / dt.
- slow_factor = dt / frame_period (1 = original speed).
- Chunking: at every tick the policy predicts dt for the next N ticks. The dt applied at a tick
  is the weighted average of all predictions made for it, w_i = exp(-k i), normalised. The paper's
  method section calls w_0 the oldest prediction (``oldest_first``, ACT's temporal ensembling);
  its k-sensitivity study reads as if large k favours the newest (``newest_first``). Both are here.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from top_core.errors import ConfigError, InvalidInputError

DT_MIN = 0.01
DT_MAX = 0.1
FRAME_PERIOD = 0.01
WEIGHT_ORDERS = ("oldest_first", "newest_first")


def clamp_dt(dt: float, dt_min: float = DT_MIN) -> float:
    """Clamp to [dt_min, DT_MAX]; NaN is an error, never silently clamped. ``dt_min`` below DT_MIN
    is only for catching up with a live source (:mod:`top_core.retiming.catchup`)."""
    if not np.isfinite(dt):
        raise InvalidInputError(f"dt={dt!r} is not finite")
    return float(min(max(dt, dt_min), DT_MAX))


def chunk_weights(n: int, k: float, order: str) -> np.ndarray:
    """Weights for n predictions of one tick, indexed by age (0 = made this tick, n-1 = oldest).

    ``newest_first``: w = exp(-k * age); ``oldest_first``: w = exp(-k * (n-1-age)), i.e. w_0 is the
    oldest prediction. Normalised to sum 1. k = 0 is a plain mean.
    """
    if order not in WEIGHT_ORDERS:
        raise ConfigError(f"weight order {order!r} is not one of {list(WEIGHT_ORDERS)}")
    if not (k >= 0.0 and np.isfinite(k)):
        raise ConfigError(f"chunk weight k={k!r} must be a finite number >= 0")
    age = np.arange(n, dtype=np.float64)
    idx = age if order == "newest_first" else (n - 1 - age)
    w = np.exp(-k * idx)
    return w / w.sum()


class ChunkBlender:
    """Temporal ensembling of dt chunks.

    Call ``push(chunk)`` once per tick with the chunk predicted at this tick (length horizon,
    entry j for tick t+j); it returns the blended dt to apply at this tick.
    """

    def __init__(self, horizon: int = 10, k: float = 0.5, order: str = "oldest_first"):
        if not (1 <= horizon <= 100):
            raise ConfigError(f"chunk horizon={horizon} must be in [1, 100]")
        chunk_weights(1, k, order)  # validates k and order
        self.horizon = horizon
        self.k = k
        self.order = order
        self._chunks: deque[np.ndarray] = deque(maxlen=horizon)  # newest last

    def reset(self) -> None:
        self._chunks.clear()

    def push(self, chunk) -> float:
        c = np.asarray(chunk, dtype=np.float64).reshape(-1)
        if c.shape != (self.horizon,):
            raise InvalidInputError(f"dt chunk has {c.size} values, expected horizon={self.horizon}")
        if not np.all(np.isfinite(c)):
            raise InvalidInputError("dt chunk contains NaN or infinite values")
        self._chunks.append(np.clip(c, DT_MIN, DT_MAX))
        n = len(self._chunks)
        # prediction made `age` ticks ago covers this tick at its entry `age`
        preds = np.array([self._chunks[n - 1 - age][age] for age in range(n)])
        return float(np.dot(chunk_weights(n, self.k, self.order), preds))


@dataclass(frozen=True)
class Target:
    """The re-timed target of one tick."""

    position: np.ndarray
    velocity: np.ndarray
    orientation_6d: np.ndarray
    latent: np.ndarray | None
    playhead: float  # s of source time
    applied_dt: float
    slow_factor: float
    lag: float  # s behind the newest received frame (live sources)
    holding: bool
    hold_reason: str
    complete: bool
    frame: int  # index of the source frame at or before the playhead


class FrameStore:
    """A list of per-frame values indexed by absolute frame index, whose oldest entries can be
    forgotten: a live stream keeps only what its playhead can still look at, so a teleop session
    of any length holds a bounded buffer. ``len`` counts every frame ever appended; reading a
    forgotten frame raises IndexError naming it."""

    def __init__(self) -> None:
        self._items: list = []
        self.start = 0  # absolute index of _items[0]

    def __len__(self) -> int:
        return self.start + len(self._items)

    def append(self, item) -> None:
        self._items.append(item)

    def __getitem__(self, i: int):
        if i < 0:
            i += len(self)
        if i < self.start:
            raise IndexError(f"frame {i} was forgotten (frames from {self.start} on are kept)")
        return self._items[i - self.start]

    def forget_before(self, i: int) -> None:
        drop = min(max(i - self.start, 0), len(self._items))
        if drop:
            del self._items[:drop]
            self.start += drop


class ReferenceBuffer:
    """Source frames of one clip as they arrive (all of a bag clip, or a live stream), indexed by
    frame index from the clip's first frame; ``forget_before`` drops frames no one reads again."""

    def __init__(self, frame_period: float = FRAME_PERIOD):
        self.frame_period = frame_period
        self.positions = FrameStore()
        self.velocities = FrameStore()
        self.orientations = FrameStore()
        self.latents = FrameStore()
        self.final = False
        self._shape: tuple[int, ...] | None = None

    def __len__(self) -> int:
        return len(self.positions)

    @property
    def first_kept(self) -> int:
        """The oldest frame index still held."""
        return self.positions.start

    def forget_before(self, index: int) -> None:
        """Drop the frames before ``index`` (the newest frame is always kept)."""
        index = min(index, len(self) - 1)
        for store in (self.positions, self.velocities, self.orientations, self.latents):
            store.forget_before(index)

    def append(self, position, velocity, orientation_6d=None, latent=None, last: bool = False) -> None:
        if self.final:
            raise InvalidInputError("frame appended after the clip's last frame")
        p = np.asarray(position, dtype=np.float64)
        v = np.asarray(velocity, dtype=np.float64)
        if self._shape is not None and p.shape != self._shape:
            raise InvalidInputError(f"frame has {p.size} joints, the clip has {int(np.prod(self._shape))}")
        if p.shape != v.shape or not (np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
            raise InvalidInputError("frame position/velocity must be finite and of equal length")
        self._shape = p.shape
        self.positions.append(p)
        self.velocities.append(v)
        self.orientations.append(
            np.asarray(orientation_6d if orientation_6d is not None else (1, 0, 0, 0, 1, 0), dtype=np.float64)
        )
        self.latents.append(None if latent is None else np.asarray(latent, dtype=np.float32))
        self.final = bool(last)

    @property
    def newest_time(self) -> float:
        return (len(self) - 1) * self.frame_period


class Playhead:
    """Advances through a ReferenceBuffer at the speed dt dictates, never past known frames."""

    def __init__(self, buffer: ReferenceBuffer, control_period: float = 0.02):
        if not (0.0 < control_period <= 1.0):
            raise ConfigError(f"control_period={control_period} must be in (0, 1] s")
        self.buffer = buffer
        self.control_period = control_period
        self.time = 0.0
        self.started = False

    def advance(self, dt: float, hold: str = "", dt_min: float = DT_MIN) -> Target:
        """One tick at execution time ``dt`` per source interval. ``hold`` forces a hold with that reason."""
        buf = self.buffer
        if len(buf) == 0:
            raise InvalidInputError("no reference frames yet")
        dt = clamp_dt(dt, dt_min)
        end = buf.newest_time
        reason = hold
        if not reason:
            step = self.control_period * buf.frame_period / dt
            wanted = self.time + step if self.started else 0.0
            self.started = True
            if wanted > end + 1e-12:
                reason = "end_of_motion" if buf.final else "starved"
                wanted = end
            self.time = wanted
        t = self.time
        complete = buf.final and t >= end - 1e-12
        if complete and not reason:
            reason = "end_of_motion"
        return self._interpolate(t, dt, reason)

    def _interpolate(self, t: float, dt: float, reason: str) -> Target:
        buf = self.buffer
        x = t / buf.frame_period
        i = min(int(np.floor(x + 1e-9)), len(buf) - 1)
        j = min(i + 1, len(buf) - 1)
        a = float(np.clip(x - i, 0.0, 1.0)) if j > i else 0.0
        pos = (1 - a) * buf.positions[i] + a * buf.positions[j]
        holding = bool(reason)
        vel = (
            np.zeros_like(pos)
            if holding
            else ((1 - a) * buf.velocities[i] + a * buf.velocities[j]) * (buf.frame_period / dt)
        )
        ori = (1 - a) * buf.orientations[i] + a * buf.orientations[j]
        lat = buf.latents[i] if a < 0.5 or buf.latents[j] is None else buf.latents[j]
        return Target(
            position=pos,
            velocity=vel,
            orientation_6d=ori,
            latent=lat,
            playhead=t,
            applied_dt=dt,
            slow_factor=dt / buf.frame_period,
            lag=buf.newest_time - t,
            holding=holding,
            hold_reason=reason,
            complete=buf.final and t >= buf.newest_time - 1e-12,
            frame=i,
        )
