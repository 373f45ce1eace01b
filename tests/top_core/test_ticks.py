"""The lockstep tick protocol: each stamp answered once, repeats get the same answer."""

from top_core.ticks import TickSync


def test_a_new_stamp_is_a_tick_once_and_its_repeat_gets_the_same_answer():
    s = TickSync()
    assert s.is_new(10) and s.repeat(10) is None
    s.take(10)
    assert not s.is_new(10) and s.repeat(10) is None  # taken, not answered yet: nothing to repeat
    s.answered(10, "a10")
    assert s.repeat(10) == "a10" and not s.is_new(10) and not s.is_new(5)
    assert s.is_new(20) and s.repeat(20) is None
    s.take(20)
    assert s.repeat(10) is None  # an older stamp is neither a tick nor repeated
    s.answered(20, "a20")
    assert s.repeat(20) == "a20"


def test_a_released_tick_is_new_again():
    s = TickSync()
    s.take(10)
    s.answered(10, "a10")
    s.take(20)
    s.release()  # tick 20 left unanswered (e.g. waiting for the reference)
    assert s.is_new(20) and s.repeat(20) is None
    s.take(20)
    s.answered(20, "a20")
    assert s.repeat(20) == "a20" and not s.is_new(15)
