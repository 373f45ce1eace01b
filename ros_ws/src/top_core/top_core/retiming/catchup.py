"""Live-lag policy: how the time optimizer keeps a live (teleop) reference within ``max_lag``.

TOP slows the reference down (dt > 0.01 s per source interval) when the motion is hard to
balance. A recorded clip can afford that; a live operator cannot wait forever: every slowed
second adds to the *lag* between the playhead and the newest live frame. This module decides,
every control tick, the dt to apply instead of the dt the policy wants.

Terms (top_core.retiming): dt is the execution time of one 0.01 s source interval; dt = 0.01
plays at the original speed, dt < 0.01 faster than the operator moved (catching up), the floor
``dt_floor`` (0.005: twice the original speed) is the fastest. Reference speed is the norm
over joints of the reference velocity at the playhead (rad/s, at the original speed).

Behaviour:

- **Idle**: the policy's dt passes through unchanged while the lag plus the lag that would
  still build up while ramping down to the original speed (``lag_growth``) stays below
  ``max_lag``, and again once the lag falls below ``release_fraction * max_lag``.
- **Catching up** starts when that sum plus ``engage_margin`` (lag still in flight) reaches
  ``max_lag`` (so the ramp ends at the bound instead of overshooting it by up to 0.7 s when the
  policy plays 10x slower) and ends below the release level. The target dt is
  ``dt_catch = dt_floor + (dt_original - dt_floor) * (1 - s)`` with
  ``s = max(0, 1 - (speed / static_speed)^2)`` (1 when still, 0 from ``static_speed`` on), so
  near-static stretches are compressed the most and motion plays at the original speed (the
  policy's slow-down is overridden there, but it adds no lag).
- **Never faster than the operator on motion**: at or above ``static_speed`` the applied dt is
  at least ``dt_original``, at any lag. When the still stretches cannot absorb the lag, it grows
  past the bound (the teleop session summary reports the time over it).
- **Never jumping**: the applied dt is ``policy_dt * ratio``, and the ratio (1 when idle)
  moves towards its target at most ``max_log_rate`` per second in log space, so engaging,
  releasing and speed changes all ramp. The policy's own dt changes pass through as it
  intends (its chunks are already blended), except that while catching up (or at the bound)
  the applied dt rises at most ``max_log_rate`` per second as well, so a policy that suddenly
  slows down cannot push the lag past the bound faster than the ramp takes it back.

Output is always within ``[dt_floor, policy_dt]``: catch-up only ever speeds up, and only still
stretches beyond the operator's own speed. The ramp of the ratio applies within still stretches;
entering motion from a compressed still stretch, the dt steps up to the operator's speed.

Integration (the time optimizer, per control tick, for live clips)::

    catchup = CatchUp(CatchUpConfig(max_lag=1.0))
    dt = catchup.step(lag=target.lag, policy_dt=dt_policy,
                      speed=reference_speed(velocity_at_playhead), period=control_period)

NOTE: ``top_core.retiming.Playhead.advance`` clamps dt to [0.01, 0.1]; for live clips the
lower clamp must become ``dt_floor`` or catching up never happens.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from top_core.config import check_range
from top_core.errors import InvalidInputError
from top_core.retiming.playhead import DT_MAX, DT_MIN, FRAME_PERIOD

POLICY_DT_RANGE = (DT_MIN, DT_MAX)  # s, what the TOP policy may ask for


@dataclass(frozen=True)
class CatchUpConfig:
    max_lag: float = 1.0  # s behind the newest live frame
    release_fraction: float = 0.5  # catch-up ends below release_fraction * max_lag
    dt_floor: float = 0.005  # s per source interval: the fastest playback (2x)
    dt_original: float = FRAME_PERIOD  # s per source interval: the source's own speed
    static_speed: float = 0.5  # rad/s from which a stretch counts as motion (never compressed)
    max_log_rate: float = 2.0  # 1/s, largest |d ln(dt ratio) / dt|
    # s of lag not yet visible when the decision is made: live frames reach the time optimizer
    # through the encoder in bursts (up to ~0.1 s late on a loaded machine: a lockstep teleop
    # session measured 0.11 s past the bound with no margin), so catching up starts this early.
    engage_margin: float = 0.15

    def __post_init__(self):
        check_range("max_lag", self.max_lag, 0.05, 60.0)
        check_range("release_fraction", self.release_fraction, 0.0, 0.95)
        check_range("dt_floor", self.dt_floor, 0.001, self.dt_original)
        check_range("dt_original", self.dt_original, 0.001, POLICY_DT_RANGE[0])
        check_range("static_speed", self.static_speed, 1e-3, 100.0)
        check_range("max_log_rate", self.max_log_rate, 0.01, 100.0)
        check_range("engage_margin", self.engage_margin, 0.0, 0.5 * self.max_lag)


def reference_speed(velocity) -> float:
    """Norm over joints (rad/s) of a reference velocity vector; NaN/inf is an error."""
    v = np.asarray(velocity, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise InvalidInputError("reference velocity contains NaN or infinite values")
    return float(np.linalg.norm(v))


def _check(lag: float, policy_dt: float, speed: float) -> None:
    if not (lag >= -1e-9 and math.isfinite(lag)):
        raise InvalidInputError(f"lag={lag!r} s must be finite and >= 0 (newest live frame minus playhead)")
    lo, hi = POLICY_DT_RANGE
    if not (lo - 1e-12 <= policy_dt <= hi + 1e-12):
        raise InvalidInputError(f"policy_dt={policy_dt!r} s is outside [{lo}, {hi}]")
    if not (speed >= 0.0 and math.isfinite(speed)):
        raise InvalidInputError(f"reference speed={speed!r} rad/s must be finite and >= 0")


def lag_growth(dt_now: float, config: CatchUpConfig) -> float:
    """Lag (s) that builds up while dt ramps from ``dt_now`` down to the original speed at the
    largest allowed rate: the integral of 1 - dt_original / dt(t) over the ramp, in closed form."""
    c = config
    if not dt_now > c.dt_original:
        return 0.0
    ramp = math.log(dt_now / c.dt_original) / c.max_log_rate
    return ramp - (1.0 - c.dt_original / dt_now) / c.max_log_rate


def catchup_dt(speed: float, config: CatchUpConfig) -> float:
    """dt (s per source interval) wanted while catching up, before rate limiting: a stretch
    at or above ``static_speed`` plays at the operator's speed (never faster: fast motion is
    what topples the robot), a stiller one faster, down to ``dt_floor`` when still, whatever the
    lag: past the bound fast stretches are still never compressed (the lag then exceeds the
    bound, and the session summary counts the time over it)."""
    c = config
    s = max(0.0, 1.0 - (speed / c.static_speed) ** 2)  # 1 when still, 0 from static_speed on
    return c.dt_floor + (c.dt_original - c.dt_floor) * (1.0 - s)


class CatchUp:
    """Stateful live-lag policy: call ``step`` once per control tick (see the module docstring)."""

    def __init__(self, config: CatchUpConfig | None = None):
        self.config = config or CatchUpConfig()
        self.reset()

    def reset(self) -> None:
        self.engaged = False
        self.ratio = 1.0  # applied dt / policy dt, in (0, 1]
        self.target = 1.0
        self.last_dt: float | None = None

    def step(self, lag: float, policy_dt: float, speed: float, period: float = 0.02) -> float:
        """dt to apply this tick. ``lag`` s, ``policy_dt`` s in [0.01, 0.1], ``speed`` rad/s,
        ``period`` s of control time since the previous call."""
        _check(lag, policy_dt, speed)
        if not (0.0 < period <= 1.0):
            raise InvalidInputError(f"period={period!r} s is outside (0, 1]")
        c = self.config
        if lag < c.release_fraction * c.max_lag:
            self.engaged = False
        if lag + lag_growth(policy_dt * self.ratio, c) + c.engage_margin >= c.max_lag:
            self.engaged = True
        self.target = min(catchup_dt(speed, c) / policy_dt, 1.0) if self.engaged else 1.0
        step = c.max_log_rate * period
        log_ratio = math.log(self.ratio)
        log_ratio += min(max(math.log(self.target) - log_ratio, -step), step)
        dt = min(max(policy_dt * min(math.exp(log_ratio), 1.0), c.dt_floor), policy_dt)
        if (self.engaged or lag >= c.max_lag) and self.last_dt is not None:
            # NOTE: while catching up (or at the bound) the applied dt may also rise only at
            # max_log_rate: a policy that jumps to a slower dt (0.012 -> 0.1 in a few ticks)
            # otherwise adds lag faster than the ratio ramp can take it back (overshoots of
            # 0.15-0.6 s past the bound in the closed-loop test, 0.37 s in a teleop session).
            dt = max(min(dt, self.last_dt * math.exp(step)), c.dt_floor)
        if speed >= c.static_speed:
            # a fast stretch never plays faster than the operator, even on the tick the ramp from
            # a compressed still stretch reaches it
            dt = max(dt, min(c.dt_original, policy_dt))
        self.ratio = dt / policy_dt  # NOTE: from the clamped dt, so that the ratio never winds up below the floor
        self.last_dt = dt
        return dt

    @property
    def speedup(self) -> float:
        """Current playback speed-up over what the policy asked for (1 = none)."""
        return 1.0 / self.ratio
