import numpy as np
import pytest

from top_core.errors import ConfigError, InvalidInputError
from top_core.retiming import TimeOptimizerCore


def feed(core, source="c", n=11, start=0.0):
    for k in range(n):
        core.add_frame(source, k, [start + 0.01 * k], [1.0], last=k == n - 1)


def test_fixed_mode_plays_at_the_set_speed_and_holds_at_the_end():
    core = TimeOptimizerCore("fixed", fixed_dt=0.02)
    assert core.tick() is None  # nothing buffered yet
    feed(core)
    ts = [core.tick() for _ in range(15)]
    heads = [t.playhead for t in ts]
    assert heads[:3] == pytest.approx([0.0, 0.01, 0.02])
    assert ts[-1].complete and ts[-1].hold_reason == "end_of_motion" and heads[-1] == pytest.approx(0.1)
    assert ts[-1].velocity[0] == 0.0 and ts[1].velocity[0] == pytest.approx(0.5)


def test_clips_are_played_in_order():
    core = TimeOptimizerCore("fixed", fixed_dt=0.01)
    feed(core, "a", n=5)
    feed(core, "b", n=5, start=1.0)
    seen = []
    for _ in range(12):
        t = core.tick()
        seen.append((core.current.source_id, round(t.playhead, 3)))
    assert seen[0] == ("a", 0.0) and ("b", 0.0) in seen
    assert core.completed == ["a", "b"]  # both finished within 12 ticks at dt = 0.01


def test_out_of_order_and_lost_frames_are_rejected():
    core = TimeOptimizerCore("fixed")
    core.add_frame("a", 0, [0.0], [0.0])
    with pytest.raises(InvalidInputError, match="expected 1"):
        core.add_frame("a", 2, [0.0], [0.0])
    with pytest.raises(InvalidInputError, match="starts at frame 3"):
        core.add_frame("b", 3, [0.0], [0.0])


def test_learned_modes_need_a_policy_and_blend_its_chunks():
    with pytest.raises(ConfigError, match="needs a dt policy"):
        TimeOptimizerCore("top")
    with pytest.raises(ConfigError, match="not one of"):
        TimeOptimizerCore("fast")
    chunks = iter([np.full(3, 0.05), np.full(3, 0.02)])
    core = TimeOptimizerCore("top", horizon=3, k=0.0, dt_source=lambda ctx: next(chunks))
    feed(core)
    assert core.tick().applied_dt == pytest.approx(0.05)
    assert core.tick().applied_dt == pytest.approx(0.035)  # mean of the two predictions for this tick
    nc = TimeOptimizerCore("no_chunk", dt_source=lambda ctx: np.array([0.07]))
    feed(nc)
    assert nc.horizon == 1 and nc.tick().applied_dt == pytest.approx(0.07)


def test_a_bad_policy_output_is_an_error_not_a_silent_clamp():
    core = TimeOptimizerCore("top", horizon=2, dt_source=lambda ctx: np.array([np.nan, 0.02]))
    feed(core)
    with pytest.raises(InvalidInputError):
        core.tick()


def test_live_lag_is_bounded_by_catching_up_on_static_stretches():
    """A live source streams at 1x while the policy asks for 5x slower: the lag stays bounded."""
    core = TimeOptimizerCore("fixed", fixed_dt=0.05, max_lag=0.5)
    lags, dts = [], []
    k = 0
    for _tick in range(1500):  # 30 s
        for _ in range(2):  # the operator produces 2 source frames per 0.02 s tick
            core.add_frame("live", k, [0.0], [0.0], live=True)  # a still operator: compressible
            k += 1
        t = core.tick()
        lags.append(t.lag)
        dts.append(t.applied_dt)
    assert max(lags) < 0.5 * 1.1
    assert min(dts) < 0.01  # catching up plays faster than the original speed
    assert max(abs(a - b) for a, b in zip(dts, dts[1:], strict=False)) < 0.01  # ramps, never jumps


def test_a_policy_period_of_two_control_ticks_asks_the_dt_source_every_other_tick_and_holds_its_dt():
    calls = []

    def source(context):
        calls.append(len(calls))
        return np.full(10, 0.02 + 0.01 * len(calls))  # a different dt at every call

    core = TimeOptimizerCore("speed_limit", control_period=0.01, dt_source=source, policy_period=0.02, k=0.0)
    feed(core, n=101)
    dts = [core.tick().applied_dt for _ in range(6)]
    assert len(calls) == 3 and core.decimation == 2
    assert dts[0] == dts[1] and dts[2] == dts[3] and dts[4] == dts[5] and dts[0] != dts[2]
    # a 0.01 s tick advances the playhead half as far as a 0.02 s tick at the same dt
    one = TimeOptimizerCore("fixed", fixed_dt=0.02, control_period=0.01)
    feed(one)
    assert [one.tick().playhead for _ in range(3)] == pytest.approx([0.0, 0.005, 0.01])


def test_a_policy_period_that_is_not_a_whole_multiple_of_the_control_period_is_refused():
    with pytest.raises(ConfigError, match="policy_period=0.015 s is not a whole multiple of control_period=0.01"):
        TimeOptimizerCore("fixed", control_period=0.01, policy_period=0.015)
    with pytest.raises(ConfigError, match="policy_period=0.005"):
        TimeOptimizerCore("fixed", control_period=0.01, policy_period=0.005)


def test_a_live_clip_keeps_a_bounded_buffer_however_long_the_session():
    from top_core.retiming.optimizer import LIVE_HISTORY_FRAMES

    core = TimeOptimizerCore("speed_limit", dt_source=lambda c: np.full(10, 0.01))
    n = 5000  # 50 s of operator motion, played as it arrives
    for k in range(n):
        core.add_frame("live", k, [0.01 * k], [1.0], live=True)
        if k >= 2 and k % 2 == 0:
            t = core.tick()
    buf = core.current.buffer
    assert len(buf) == n and t.frame > n - 100  # the playhead kept up
    assert buf.first_kept >= t.frame - LIVE_HISTORY_FRAMES - 2
    assert len(buf.positions._items) <= LIVE_HISTORY_FRAMES + 110  # bounded, not 5000
    with pytest.raises(IndexError, match="frame 0 was forgotten"):
        buf.positions[0]
    assert buf.positions[-1][0] == pytest.approx(0.01 * (n - 1))


def test_a_recorded_clip_is_never_trimmed():
    core = TimeOptimizerCore("fixed", fixed_dt=0.01)
    feed(core, n=500)
    for _ in range(300):
        core.tick()
    assert core.current.buffer.first_kept == 0
