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
