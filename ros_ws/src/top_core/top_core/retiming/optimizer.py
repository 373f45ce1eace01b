"""The time optimizer's core (pure): buffers reference clips, re-times them each control tick.

Modes (the paper's comparison rows):
- ``fixed``: constant dt (the "w/o TOP" baselines: 0.01, 0.03, 0.05 s).
- ``top``: the learned policy predicts a chunk of N dt values each tick, blended (ChunkBlender).
- ``no_chunk``: the learned policy with N = 1.
- ``no_prior``: the learned policy without the latent z (paired with the lower-body policy
  trained without z).
- ``speed_limit``, ``zmp_preview``: the baseline re-timers of :mod:`top_core.retiming.retimers`
  (a joint speed limit; a ZMP preview on the robot's centroidal model), chunked and blended like TOP.
The dt source is a callable ``(context) -> chunk``: the caller wires the ONNX policy or the
re-timer in (``top_policies.time_optimizer.make_dt_source``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from top_core.config import whole_ratio
from top_core.errors import ConfigError, InvalidInputError
from top_core.retiming.catchup import CatchUp, CatchUpConfig, reference_speed
from top_core.retiming.playhead import DT_MAX, DT_MIN, ChunkBlender, Playhead, ReferenceBuffer, Target
from top_core.retiming.retimers import RETIMER_MODES

POLICY_MODES = ("top", "no_chunk", "no_prior")
# frames of a live clip kept behind the playhead's frame (2 s at 100 Hz): what any dt source or
# re-timer looks back at is one frame; the rest of a session's past is dropped as it plays
LIVE_HISTORY_FRAMES = 200
MODES = ("fixed", *POLICY_MODES, *RETIMER_MODES)


@dataclass
class ClipFrames:
    source_id: str
    buffer: ReferenceBuffer
    live: bool = False


def policy_decimation(policy_period: float, control_period: float) -> int:
    """Control ticks per policy tick: ``policy_period / control_period``, a whole number >= 1."""
    if not (control_period > 0.0 and policy_period > 0.0):
        raise ConfigError(f"policy_period={policy_period} s, control_period={control_period} s: both must be > 0")
    n = whole_ratio(policy_period, control_period)
    if n is None:
        raise ConfigError(
            f"policy_period={policy_period} s is not a whole multiple of control_period={control_period} s"
        )
    return n


class TimeOptimizerCore:
    def __init__(
        self,
        mode: str = "fixed",
        fixed_dt: float = 0.01,
        control_period: float = 0.02,
        horizon: int = 10,
        k: float = 0.5,
        weight_order: str = "oldest_first",
        dt_source: Callable[[dict], np.ndarray] | None = None,
        max_lag: float = 1.0,
        policy_period: float | None = None,
    ):
        """``policy_period``: how often the dt source is asked (default: every control tick); a
        whole multiple of ``control_period``, so a policy trained at 0.02 s runs in a 0.01 s
        loop at its own rate and its dt holds for the ticks in between (zero-order hold)."""
        if mode not in MODES:
            raise ConfigError(f"time_optimizer mode {mode!r} is not one of {list(MODES)}")
        if not (DT_MIN <= fixed_dt <= DT_MAX):
            raise ConfigError(f"fixed_dt={fixed_dt} is outside [{DT_MIN}, {DT_MAX}] s")
        if mode != "fixed" and dt_source is None:
            raise ConfigError(f"mode {mode!r} needs a dt policy (dt_source)")
        self.mode = mode
        self.fixed_dt = fixed_dt
        self.control_period = control_period
        self.policy_period = control_period if policy_period is None else policy_period
        self.decimation = policy_decimation(self.policy_period, control_period)
        self._phase = 0  # non-hold ticks since the dt source was last asked, modulo decimation
        self._policy_dt = fixed_dt
        self.horizon = 1 if mode == "no_chunk" else horizon
        self.blender = ChunkBlender(self.horizon, k, weight_order)
        self.dt_source = dt_source
        self.clips: deque[ClipFrames] = deque()
        self.current: ClipFrames | None = None
        self.playhead: Playhead | None = None
        self.last_chunk = np.full(self.horizon, fixed_dt)
        self.completed: list[str] = []
        # Live sources: the lag behind the operator is bounded (catch up on near-static stretches).
        self.catchup = CatchUp(CatchUpConfig(max_lag=max_lag))

    # ---------------------------------------------------------------- input
    def add_frame(
        self,
        source_id: str,
        frame_index: int,
        position,
        velocity,
        orientation_6d=None,
        latent=None,
        last: bool = False,
        live: bool = False,
    ) -> None:
        """Append one source frame. A new source_id (or frame 0) starts a new clip, queued behind the current."""
        tail = self.clips[-1] if self.clips else self.current
        if tail is None or tail.source_id != source_id or frame_index == 0 or tail.buffer.final:
            if frame_index != 0:
                raise InvalidInputError(f"clip {source_id!r} starts at frame {frame_index}, expected 0 (frames lost?)")
            tail = ClipFrames(source_id, ReferenceBuffer(), live)
            self.clips.append(tail)
        if frame_index != len(tail.buffer):
            raise InvalidInputError(
                f"clip {source_id!r}: frame {frame_index} arrived, expected {len(tail.buffer)} (out of order or lost)"
            )
        tail.buffer.append(position, velocity, orientation_6d, latent, last)

    # ---------------------------------------------------------------- tick
    def tick(self, hold: str = "", context: dict | None = None) -> Target | None:
        """Advance one control tick. Returns None while no reference has arrived."""
        if self.current is None or (self.current.buffer.final and self._done()):
            if self.current is not None and self.current.source_id not in self.completed:
                self.completed.append(self.current.source_id)
            if self.clips:
                self.current = self.clips.popleft()
                self.playhead = Playhead(self.current.buffer, self.control_period)
                self.blender.reset()
                self.catchup.reset()
                self._phase = 0
            elif self.current is None:
                return None
        ph = self.playhead
        assert ph is not None  # every current clip got its playhead when it became current
        if hold:
            dt = self.fixed_dt
        else:
            if self._phase == 0:
                self._policy_dt = self._dt(context or {})
            dt = self._policy_dt
            self._phase = (self._phase + 1) % self.decimation
        if self.current.live and not hold:
            buf = self.current.buffer
            i = min(int(ph.time / buf.frame_period), len(buf) - 1)
            dt = self.catchup.step(
                lag=buf.newest_time - ph.time,
                policy_dt=dt,
                speed=reference_speed(buf.velocities[i]),
                period=self.control_period,
            )
            target = ph.advance(dt, hold=hold, dt_min=self.catchup.config.dt_floor)
            # a live stream never ends: keep only what a tick can still look back at
            self.current.buffer.forget_before(target.frame - LIVE_HISTORY_FRAMES)
            return target
        return ph.advance(dt, hold=hold)

    def _done(self) -> bool:
        p = self.playhead
        return p is not None and p.started and p.time >= p.buffer.newest_time - 1e-12

    def _dt(self, context: dict) -> float:
        if self.mode == "fixed":
            self.last_chunk = np.full(self.horizon, self.fixed_dt)
            return self.fixed_dt
        assert self.dt_source is not None  # the constructor refuses a policy mode without one
        chunk = np.asarray(self.dt_source({**context, "playhead": self.playhead}), dtype=np.float64).reshape(-1)
        if chunk.size != self.horizon or not np.all(np.isfinite(chunk)):
            raise InvalidInputError(f"dt policy returned {chunk.size} values (need {self.horizon}) or non-finite")
        self.last_chunk = np.clip(chunk, DT_MIN, DT_MAX)
        return self.blender.push(self.last_chunk)
