import pytest

from top_sim_bridge.pacing import DeadlineClock


def test_on_time_ticks_never_miss_and_a_stall_counts_once():
    c = DeadlineClock(0.02, first_due=0.0)
    assert not any(c.tick(0.02 * k + 0.005) for k in range(50))  # jitter below a period
    assert c.tick(1.0 + 0.5)  # a 0.5 s stall: one miss
    assert not any(c.tick(1.5 + 0.02 * k) for k in range(1, 50))  # back on the new schedule
    assert (c.misses, c.ticks) == (1, 100)


def test_a_slow_loop_misses_every_tick_it_is_late():
    c = DeadlineClock(0.02, first_due=0.0)
    misses = [c.tick(0.05 * k) for k in range(1, 11)]  # 50 ms per tick against 20 ms
    assert sum(misses) >= 5


def test_period_must_be_positive():
    with pytest.raises(ValueError, match="period"):
        DeadlineClock(0.0, first_due=0.0)


def test_a_burst_of_queued_timer_events_after_an_overrun_is_one_tick():
    # a callback overran 3 periods; the executor queued an event for each: they fire back to back
    c = DeadlineClock(0.02, first_due=0.02)
    assert c.due(0.02) and not c.tick(0.02)
    burst = [0.02 + 0.08 + 1e-4 * k for k in range(4)]
    ticks = [t for t in burst if c.due(t) and (c.tick(t) or True)]
    assert ticks == burst[:1] and c.misses == 1  # the late tick counts once, its extras are dropped
    assert not c.due(c.next_tick - 0.011) and c.due(c.next_tick - 0.009)


def test_a_tick_late_by_less_than_a_period_keeps_the_schedule_and_the_next_is_due():
    c = DeadlineClock(0.02, first_due=0.02)
    assert c.due(0.034) and not c.tick(0.034)  # 0.014 s late: not a miss
    assert c.next_tick == pytest.approx(0.04) and c.due(0.04)
