"""Playback schedule of a motion bag against a clock (sim or wall time). No rclpy.

The playhead is in source seconds since playback started; it advances by ``rate`` times the
clock's advance (a clock that jumps back, as after a sim reset, does not move it back). A
frame is due when its source time is at most ``lead_time * rate`` ahead of the playhead, so the
consumer always holds about ``lead_time`` seconds (of clock) of future motion and never the
whole bag. At most ``max_burst`` frames come out per call, so a large clock jump does not
flood the consumer either.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from top_core.errors import ConfigError
from top_motion.bag import Frame
from top_motion.clip import DT


@dataclass(frozen=True)
class PlaybackConfig:
    rate: float = 1.0  # source seconds per clock second
    lead_time: float = 2.0  # clock seconds of motion published ahead of the playhead
    start_offset: float = 0.0  # s of the bag skipped at the start
    loop: bool = False
    max_burst: int = 50  # frames per call at most

    def __post_init__(self) -> None:
        if not (0.01 <= self.rate <= 100.0):
            raise ConfigError(f"rate={self.rate}: valid range [0.01, 100]")
        if not (0.0 <= self.lead_time <= 60.0):
            raise ConfigError(f"lead_time={self.lead_time} s: valid range [0, 60]")
        if not (0.0 <= self.start_offset <= 1e6):
            raise ConfigError(f"start_offset={self.start_offset} s: valid range [0, 1e6]")
        if not (1 <= self.max_burst <= 100000):
            raise ConfigError(f"max_burst={self.max_burst}: valid range [1, 100000]")


class Playback:
    """Which frames of the bag are due, call by call.

    ``open_frames(start_ns)`` returns an iterator over the bag's frames from bag time
    ``start_ns`` (a fresh one on every loop); ``bag_start_ns`` is the bag's first timestamp.
    """

    def __init__(self, open_frames: Callable[[int], Iterator[Frame]], bag_start_ns: int, config: PlaybackConfig):
        self.config = config
        self._open = open_frames
        self._start_ns = int(bag_start_ns) + int(round(config.start_offset * 1e9))
        self.playhead = 0.0  # source s since playback started (all loops)
        self.loops = 0  # completed passes over the bag
        self.published = 0  # frames handed out
        self.last_due: float | None = None
        self.exhausted = False  # no frame will come any more (end of bag, not looping)
        self._base = 0.0  # source s at which this pass's first frame is due
        self._it: Iterator[Frame] | None = None
        self._next: Frame | None = None
        self._in_pass = 0

    def advance(self, clock_dt: float) -> None:
        """Move the playhead by ``rate * clock_dt`` (clock seconds; negative or NaN: no move)."""
        if clock_dt > 0.0:  # NOTE: written so that NaN does not move the playhead
            self.playhead += self.config.rate * clock_dt

    def due_time(self, frame: Frame) -> float:
        """Playhead value (source s) at which ``frame`` plays."""
        return self._base + (frame.timestamp_ns - self._start_ns) * 1e-9

    @property
    def horizon(self) -> float:
        return self.playhead + self.config.lead_time * self.config.rate

    def due(self) -> list[tuple[float, Frame]]:
        """(due time, frame) of the frames that are due now, in bag order, at most max_burst."""
        out: list[tuple[float, Frame]] = []
        horizon = self.horizon + 1e-9
        while len(out) < self.config.max_burst:
            f = self._peek()
            if f is None:
                break
            t = self.due_time(f)
            if t > horizon:
                break
            out.append((t, f))
            self._next = None
            self.last_due = t
            self.published += 1
            self._in_pass += 1
        return out

    @property
    def finished(self) -> bool:
        """Every frame handed out and the playhead past the last one: the bag has been played."""
        return self.exhausted and self._next is None and (self.last_due is None or self.playhead >= self.last_due)

    def _peek(self) -> Frame | None:
        if self._next is not None or self.exhausted:
            return self._next
        if self._it is None:
            self._it = self._open(self._start_ns)
        f = next(self._it, None)
        if f is None:
            if self.config.loop and self._in_pass > 0:
                self.loops += 1
                self._in_pass = 0
                self._base = (self.last_due or 0.0) + DT
                self._it = self._open(self._start_ns)
                f = next(self._it, None)
            if f is None:
                self.exhausted = True
                return None
        self._next = f
        return f
