"""Deadline accounting of the realtime mode (pure): a tick more than one period behind its
schedule is a miss; the schedule then re-syncs to now, so one stall counts once. A timer event
more than half a period before the next tick is due is not a tick (``due``): an executor that
queues one event per period that elapsed during an overrunning callback (rclpy's
EventsExecutor does) would otherwise fire a burst of ticks back to back."""

from __future__ import annotations


class DeadlineClock:
    def __init__(self, period: float, first_due: float):
        if not period > 0.0:
            raise ValueError(f"period must be > 0 s, got {period}")
        self.period = period
        self.next_tick = first_due  # wall time the first tick is due
        self.misses = 0
        self.ticks = 0

    def due(self, now: float) -> bool:
        """Whether a timer event at wall time ``now`` is a tick (not one of a burst's extras)."""
        return now >= self.next_tick - 0.5 * self.period

    def tick(self, now: float) -> bool:
        """Account one tick at wall time ``now``; True when it missed its deadline."""
        self.ticks += 1
        missed = now - self.next_tick > self.period
        if missed:
            self.misses += 1
            self.next_tick = now
        self.next_tick += self.period
        return missed
