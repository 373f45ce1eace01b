"""Assemble encoder windows from a stream of motion frames, one clip at a time (pure, no ROS).

Frames arrive in source order. For each frame t the window holds the frames nearest to the
times t + k * control_period, k = -W .. W (source frames 0.01 s apart: every second frame,
exactly the training windows). A frame's window is *ready*:

- offline (default): once a frame at or after t + W * control_period has arrived, or the clip
  ended (``last_frame``, or a new clip started): missing future frames repeat the last frame;
- ``live_pad_future``: immediately; the future half repeats the newest frame (the frame itself).

Windows come out in frame order. Before the clip's first frame the window repeats it (edge
padding, as in training).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from top_core.errors import InvalidInputError

TIME_TOLERANCE = 1e-6  # s: source_time is rounded to 1e-9 s, sums of periods are not exact


@dataclass
class StreamFrame:
    source_id: str
    frame_index: int
    source_time: float  # s, on the source clock
    last_frame: bool
    features: np.ndarray  # (D,) raw frame in FrameLayout order
    payload: object = None  # carried to the output untouched (the message)
    received: float = 0.0  # monotonic s when it arrived (latency bookkeeping)


@dataclass
class ReadyWindow:
    frame: StreamFrame
    window: np.ndarray  # (2W+1, D)
    future_padded: bool  # live mode: the future half is the frame itself repeated (future unknown)


class WindowAssembler:
    def __init__(self, window_half: int, control_period: float, live_pad_future: bool = False):
        if window_half < 1 or not (control_period > 0):
            raise InvalidInputError(f"window_half={window_half} must be >= 1 and control_period={control_period} > 0")
        self.window_half = window_half
        self.control_period = control_period
        self.live_pad_future = live_pad_future
        self.offsets = np.arange(-window_half, window_half + 1) * control_period
        self._reset()
        self.clips_started = 0
        self.clips_cut = 0  # clips that ended without last_frame (flushed by the next clip)

    def _reset(self) -> None:
        self.source_id: str | None = None
        self._frames: list[StreamFrame] = []
        self._times: list[float] = []
        self._next = 0  # index in _frames of the next frame to emit

    @property
    def active(self) -> bool:
        return self.source_id is not None

    @property
    def pending(self) -> int:
        return len(self._frames) - self._next

    def check(self, f: StreamFrame) -> None:
        """Raise InvalidInputError(detail, "out_of_order") if ``f`` cannot follow the active clip."""
        if not self.active or f.source_id != self.source_id or f.frame_index == 0:
            return
        last = self._frames[-1]
        if f.frame_index <= last.frame_index:
            raise InvalidInputError(
                f"frame_index {f.frame_index} of {f.source_id!r} does not follow "
                f"{last.frame_index} (duplicate or out of order)",
                "out_of_order",
            )
        if not (f.source_time > last.source_time):
            raise InvalidInputError(
                f"source_time {f.source_time} of {f.source_id!r} frame {f.frame_index} is not after {last.source_time}",
                "out_of_order",
            )

    def push(self, f: StreamFrame) -> list[ReadyWindow]:
        """Add a frame; return the windows that became ready, in frame order."""
        self.check(f)
        out: list[ReadyWindow] = []
        if not self.active or f.source_id != self.source_id or f.frame_index == 0:
            if self.active:
                self.clips_cut += 1
                out += self.flush()
            self.source_id = f.source_id
            self.clips_started += 1
        self._frames.append(f)
        self._times.append(float(f.source_time))
        if f.last_frame:
            out += self.flush()
            return out
        newest = f.source_time
        horizon = 0.0 if self.live_pad_future else self.window_half * self.control_period
        while (
            self._next < len(self._frames) and self._frames[self._next].source_time + horizon <= newest + TIME_TOLERANCE
        ):
            out.append(self._emit(self._next, padded=self.live_pad_future))
            self._next += 1
        self._prune()
        return out

    def flush(self) -> list[ReadyWindow]:
        """Emit every pending frame of the active clip with edge padding and end the clip."""
        out = []
        if self.active:
            # NOTE: edge padding at a clip's end is how the training windows look too, so it does
            # not count as future_padded; only live padding (an unknown future) does.
            for i in range(self._next, len(self._frames)):
                out.append(self._emit(i, padded=self.live_pad_future))
        self._reset()
        return out

    def _emit(self, i: int, padded: bool) -> ReadyWindow:
        f = self._frames[i]
        times = np.asarray(self._times)
        want = f.source_time + self.offsets
        if self.live_pad_future:
            want = np.minimum(want, f.source_time)  # the future is the frame itself: nothing newer is used
        # nearest buffered frame to each wanted time (clipped at both ends = edge padding)
        j = np.clip(np.searchsorted(times, want), 1, max(len(times) - 1, 1))
        left = times[j - 1] if len(times) > 1 else times[0]
        right = times[j] if len(times) > 1 else times[0]
        idx = np.where(np.abs(want - left) <= np.abs(right - want), j - 1, j)
        idx = np.clip(idx, 0, len(times) - 1)
        window = np.stack([self._frames[k].features for k in idx])
        return ReadyWindow(frame=f, window=window, future_padded=padded)

    def _prune(self) -> None:
        """Drop frames no window of a pending frame can reach any more."""
        if self._next >= len(self._frames):
            keep_from_time = self._times[-1] - self.window_half * self.control_period
        else:
            keep_from_time = self._frames[self._next].source_time - self.window_half * self.control_period
        # keep one frame before the oldest needed time: it may be the nearest one
        k = int(np.searchsorted(np.asarray(self._times), keep_from_time - TIME_TOLERANCE)) - 1
        if k > 64:  # amortised: prune in blocks
            del self._frames[:k]
            del self._times[:k]
            self._next -= k
