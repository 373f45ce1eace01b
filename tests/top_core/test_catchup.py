"""Live-lag policy: idle pass-through, smooth catch-up, static stretches compressed first."""

import math

import numpy as np
import pytest

from top_core.errors import ConfigError, InvalidInputError
from top_core.retiming.catchup import CatchUp, CatchUpConfig, catchup_dt, lag_growth, reference_speed

PERIOD = 0.02


@pytest.mark.parametrize("dt", [0.01, 0.023, 0.05, 0.1])
def test_below_the_bound_the_policy_dt_passes_unchanged(dt):
    c = CatchUp()
    idle_below = c.config.max_lag - lag_growth(dt, c.config) - c.config.engage_margin
    assert idle_below > 0.1
    for lag in np.linspace(0.0, idle_below - 1e-6, 50):
        assert c.step(lag, dt, speed=0.0) == dt


def test_above_the_bound_dt_ramps_below_original_speed_without_jumps():
    c = CatchUp()
    cfg = c.config
    out = [c.step(1.2, 0.05, speed=0.0, period=PERIOD) for _ in range(200)]
    assert out[0] < 0.05 and out[0] > 0.045  # no jump at engagement
    logs = np.abs(np.diff(np.log(np.r_[0.05, out])))
    assert logs.max() <= cfg.max_log_rate * PERIOD + 1e-12  # rate-limited in log space
    assert min(out) == pytest.approx(cfg.dt_floor) and min(out) < 0.01
    assert all(cfg.dt_floor <= d <= 0.05 for d in out)


def test_static_stretches_are_compressed_more_than_fast_ones():
    cfg = CatchUpConfig()
    speeds = [0.0, 0.2, 0.5, 1.0, 3.0, 10.0]
    dts = [catchup_dt(s, cfg) for s in speeds]
    assert dts == sorted(dts) and dts[0] == pytest.approx(cfg.dt_floor)
    # motion (from static_speed on): the operator's own speed (the lag does not enter)
    assert all(catchup_dt(s, cfg) == cfg.dt_original for s in (0.5, 1.0, 10.0))


def test_a_fast_stretch_past_the_bound_is_never_played_faster_than_the_operator():
    """All motion, no still stretch to compress, the policy slowing it five times: near the bound
    the motion plays at the operator's speed (no more lag added), never faster; the lag that
    built up stays (nothing can be compressed)."""
    c = CatchUp(CatchUpConfig(max_lag=1.0))
    lags, dts, speeds = simulate(c, seconds=20.0, fast=(0.0, 5.0))  # 2 rad/s throughout
    assert np.all(dts >= c.config.dt_original - 1e-12)
    assert 0.5 < lags[-1] <= c.config.max_lag and np.ptp(lags[-100:]) < 1e-9
    # entering motion from a compressed still stretch: the first fast tick is at the operator's speed
    c = CatchUp(CatchUpConfig(max_lag=1.0))
    for _ in range(100):
        c.step(1.5, 0.012, speed=0.0)
    assert c.last_dt < 0.006
    assert c.step(1.5, 0.012, speed=2.0) == pytest.approx(0.01)


def test_lag_growth_matches_a_simulated_ramp():
    cfg = CatchUpConfig()
    for dt0 in (0.012, 0.05, 0.1):
        dt, growth = dt0, 0.0
        while dt > cfg.dt_original:
            growth += (1.0 - cfg.dt_original / dt) * 1e-4
            dt *= math.exp(-cfg.max_log_rate * 1e-4)
        assert lag_growth(dt0, cfg) == pytest.approx(growth, abs=1e-3)
    assert lag_growth(0.01, cfg) == 0.0


def test_hysteresis_releases_below_the_release_level_and_ramps_back():
    c = CatchUp()
    for _ in range(100):
        c.step(1.5, 0.03, 0.0)
    assert c.engaged
    assert c.step(0.6, 0.03, 0.0) < 0.03 and c.engaged  # still catching up above release
    first = c.step(0.4, 0.03, 0.0)
    assert not c.engaged and first < 0.03  # released, ratio ramps back
    out = [c.step(0.4, 0.03, 0.0) for _ in range(200)]
    assert out[-1] == 0.03 and np.all(np.diff(out) >= -1e-15)


def simulate(catchup: CatchUp | None, seconds=30.0, fast=(0.0, 3.0), policy_fast=0.05):
    """A live stream at real time; the playhead advances PERIOD * 0.01 / dt of source per tick.

    The reference alternates 3 s fast (2 rad/s, the policy slows to ``policy_fast``) and 2 s
    near-static (0.05 rad/s, the policy plays at 0.012)."""
    produced = playhead = 0.0
    lags, dts, speeds = [], [], []
    for _ in range(int(seconds / PERIOD)):
        produced += PERIOD
        phase = playhead % 5.0
        is_fast = fast[0] <= phase < fast[1]
        speed, want = (2.0, policy_fast) if is_fast else (0.05, 0.012)
        lag = max(produced - playhead, 0.0)
        dt = catchup.step(lag, want, speed, PERIOD) if catchup else want
        playhead = min(playhead + PERIOD * 0.01 / dt, produced)
        lags.append(produced - playhead)
        dts.append(dt)
        speeds.append(speed)
    return np.array(lags), np.array(dts), np.array(speeds)


def test_closed_loop_lag_stays_near_the_bound_and_compression_lands_on_static_stretches():
    lags, _, _ = simulate(None)
    assert lags.max() > 5.0  # without catch-up: unbounded
    c = CatchUp(CatchUpConfig(max_lag=1.0))
    lags, dts, speeds = simulate(c)
    assert lags.max() < 1.02 * c.config.max_lag  # the ramp ends at the bound
    gained = np.maximum(0.01 / dts - 1.0, 0.0) * PERIOD  # source s caught up per tick
    static = speeds < 1.0
    assert gained.sum() > 1.0 and dts.min() < 0.006
    assert gained[static].sum() > 0.8 * gained.sum()  # compression lands on static parts
    logs = np.abs(np.diff(np.log(dts)))
    # every change beyond the policy's own switch is rate-limited
    switch = np.abs(np.diff(speeds)) > 0
    assert logs[~switch].max() <= c.config.max_log_rate * PERIOD + 1e-9


@pytest.mark.parametrize(("policy_fast", "fast"), [(0.05, (1.0, 1.5)), (0.1, (0.0, 3.0)), (0.1, (1.0, 1.5))])
def test_a_policy_that_jumps_to_a_slow_dt_does_not_push_the_lag_past_the_bound(policy_fast, fast):
    """Short or very slow stretches: the policy dt jumps 0.012 -> 0.05 / 0.1 within a tick (the
    lag overshot to 1.15-1.6 s before the applied dt was rate-limited upwards while catching up)."""
    c = CatchUp(CatchUpConfig(max_lag=1.0))
    lags, dts, _ = simulate(c, policy_fast=policy_fast, fast=fast)
    assert lags.max() < 1.02 * c.config.max_lag
    assert np.any(dts > 0.012)  # the policy's slow-downs still reach the robot


@pytest.mark.parametrize(
    "args",
    [
        (math.nan, 0.02, 0.0),
        (-1.0, 0.02, 0.0),
        (0.5, 0.005, 0.0),
        (0.5, 0.2, 0.0),
        (0.5, math.nan, 0.0),
        (0.5, 0.02, -1.0),
        (0.5, 0.02, math.inf),
    ],
)
def test_bad_inputs_raise_with_the_value(args):
    with pytest.raises(InvalidInputError):
        CatchUp().step(*args)


def test_config_and_speed_helpers_validate():
    with pytest.raises(ConfigError):
        CatchUpConfig(dt_floor=0.02)
    with pytest.raises(ConfigError):
        CatchUpConfig(max_lag=float("nan"))
    assert reference_speed([3.0, 4.0]) == 5.0
    with pytest.raises(InvalidInputError):
        reference_speed([np.nan])
