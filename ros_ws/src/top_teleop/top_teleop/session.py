"""One teleop session: source -> calibration -> retargeting -> a fixed-rate frame stream (no rclpy).

The teleop node calls ``tick(now)`` from a steady-clock timer and publishes what it returns.

- **Calibration** first: from the source's own neutral poses when it has them (a file's
  first frames, the keyboard's neutral pose), else from the first ``calibration_frames``
  fresh poses of a live source (the operator stands in the neutral pose when the session
  starts). ``request_calibration()`` re-calibrates from the next poses while the stream goes on.
- **Frames** are due every ``period`` s of the session clock (steady, started at frame 0), so
  ``source_time = frame_index * period``, which is what the time optimizer's reference buffer
  assumes (0.01 s apart). A late tick publishes the frames it missed (at most ``max_burst``;
  beyond that the session clock skips ahead and ``overruns`` counts the skipped frames). A file
  is sampled at each frame's own time; a live source gives its newest pose, held while stale.
- A frame whose retargeting fails (degenerate pose) repeats the previous output with zero
  velocity; frame indices never skip.
- **Silence**: while a live source is stale (the operator sends nothing), no frames go out and
  the session clock pauses; downstream the time optimizer's buffer runs dry and it holds on the
  last frame (``holding``, reason ``starved``) instead of re-timing a pose that does not move.
  The stream resumes with the next index when poses arrive again.
- **A new operator stream** (the source's ``stream`` changes: a restarted sender) ends the
  current clip with a final frame (the last output, zero velocity, ``last``) and starts clip
  ``clip + 1`` at frame 0, recalibrating first when ``recalibrate_on_restart``.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass

import numpy as np

from top_core.config import check_range
from top_core.errors import InvalidInputError
from top_teleop.keypoints import Pose
from top_teleop.retarget import Retargeter
from top_teleop.sources import PoseSample, PoseSource


@dataclass(frozen=True)
class LiveFrame:
    index: int  # frame_index, from 0
    source_time: float  # s, index * period
    position: np.ndarray  # (15,) rad, robot.upper_joint_names order
    velocity: np.ndarray  # (15,) rad/s
    last: bool  # the clip's final frame (a file's end, or a stream that started over)
    stale: bool  # the source was stale: this frame holds
    ik_error: float  # m, wrist error of the IK (nan when retargeting failed)
    clip: int = 0  # which operator stream of the session (0, then 1 after a restart, ...)


@dataclass(frozen=True)
class TickOutput:
    frames: list[LiveFrame]
    poses: list[Pose]  # new operator poses since the previous tick (for /teleop/human_pose)
    errors: list[tuple[str, str]]  # (reason, detail) of failures this tick


class TeleopSession:
    def __init__(
        self,
        source: PoseSource,
        retargeter: Retargeter,
        *,
        period: float = 0.01,
        calibration_frames: int = 10,
        max_burst: int = 10,
        sampled: bool = False,
        label: str = "",
        recalibrate_on_restart: bool = False,
    ):
        check_range("period", period, 0.001, 0.1)
        check_range("calibration_frames", calibration_frames, 1, 1000)
        check_range("max_burst", max_burst, 1, 1000)
        self.source = source
        self.rt = retargeter
        self.period = float(period)
        self.calibration_frames = int(calibration_frames)
        self.max_burst = int(max_burst)
        self.sampled = bool(sampled)  # True: poll(source) at each frame's session time (files)
        self.label = label
        self.recalibrate_on_restart = bool(recalibrate_on_restart)
        self.t0: float | None = None
        self.sent = 0
        self.clip = 0
        self._stream: int | None = None
        self._paused = False
        self.overruns = 0
        self.ended = False
        self.failures: Counter[str] = Counter()
        self.calibration_note = ""
        self.calibrations = 0
        self._gather: list[Pose] | None = []
        self._last_seq = -1
        self._last_sample: PoseSample | None = None
        self._q = self._dq = None
        self._times: deque[float] = deque()
        self._errors: deque[float] = deque()
        if callable(getattr(source, "calibration_poses", None)):
            self._calibrate_from_source()

    # ------------------------------------------------------------ calibration
    def _calibrate_from_source(self) -> None:
        """A source with poses of its own (a recording, the keyboard's skeleton) calibrates from
        its first neutral stretch: its first ``calibration_frames`` poses, else the first later
        window of that length that the retargeter accepts as neutral (a recording that starts in
        motion is played with the calibration of its first quiet moment, and the note says so)."""
        window = self.calibration_frames * self.period
        duration = float(getattr(self.source, "duration", 0.0))
        start, first_refusal = 0.0, ""
        while True:
            if self._calibrate(list(self.source.calibration_poses(self.calibration_frames, self.period, start))):
                if start > 0.0:
                    self.calibration_note += (
                        f" (from the recording's poses at {start:.2f}-{start + window:.2f} s: its start is not "
                        f"neutral, {first_refusal.removeprefix('calibration failed: ')})"
                    )
                return
            first_refusal = first_refusal or self.calibration_note
            start += window
            if start + window > duration + 1e-9:
                self.calibration_note = f"{first_refusal}; no later stretch of {window:.2f} s is neutral either"
                return

    @property
    def calibrated(self) -> bool:
        return self.rt.calibrated

    def request_calibration(self) -> None:
        """Re-calibrate from the next ``calibration_frames`` fresh poses (the stream continues)."""
        self._gather = []

    def _calibrate(self, poses: list[Pose]) -> bool:
        try:
            cal = self.rt.calibrate(poses)
        except InvalidInputError as e:
            self.calibration_note = f"calibration failed: {e}"
            self.failures["calibration"] += 1
            return False
        self._gather = None
        self.calibration_note = cal.describe()
        self.calibrations += 1
        return True

    # ------------------------------------------------------------ ticks
    def tick(self, now: float) -> TickOutput:
        poses: list[Pose] = []
        errors: list[tuple[str, str]] = []
        frames: list[LiveFrame] = []
        if self.ended:
            return TickOutput(frames, poses, errors)
        if not self.sampled:
            sample = self.source.poll(now)
            self._last_sample = sample
            if sample.pose is not None and sample.stream != self._stream:
                if self._stream is not None:
                    self._start_next_clip(frames)
                self._stream = sample.stream
            if sample.pose is not None and sample.seq != self._last_seq:
                self._last_seq = sample.seq
                poses.append(sample.pose)
                if self._gather is not None and not sample.stale:
                    self._gather.append(sample.pose)
                    if len(self._gather) >= self.calibration_frames:
                        if not self._calibrate(self._gather):
                            errors.append(("calibration", self.calibration_note))
                            self._gather = []
        if not self.calibrated or (not self.sampled and (self._last_sample is None or self._last_sample.pose is None)):
            return TickOutput(frames, poses, errors)
        if not self.sampled and self._last_sample is not None and self._last_sample.stale:
            self._paused = self.t0 is not None  # silence: nothing to send, the session clock stops
            return TickOutput(frames, poses, errors)
        if self.t0 is None:
            self.t0 = now
        elif self._paused:  # poses again after a silence: the next frame is due now
            self.t0 = now - self.sent * self.period
            self._paused = False
        due = int(math.floor((now - self.t0) / self.period + 1e-9)) + 1 - self.sent
        if due > self.max_burst:
            skipped = due - self.max_burst
            self.overruns += skipped
            self.t0 += skipped * self.period
            due = self.max_burst
        for _ in range(max(due, 0)):
            t = self.sent * self.period
            if self.sampled:
                sample = self.source.poll(t)
                self._last_sample = sample
                poses.append(sample.pose)
            else:
                sample = self._last_sample
            frame = self._frame(sample, t, errors)
            frames.append(frame)
            self._times.append(now)
            if frame.last:
                self.ended = True
                break
        self._trim(now)
        return TickOutput(frames, poses, errors)

    def _frame(self, sample: PoseSample, t: float, errors: list) -> LiveFrame:
        err = float("nan")
        try:
            res = self.rt.step(sample.pose, self.period)
            q, dq, err = res.q, res.dq, res.ik.wrist_error
            self._errors.append(err)
        except InvalidInputError as e:
            self.failures["retarget"] += 1
            errors.append(("retarget", str(e)))
            q = self._q if self._q is not None else self.rt.filter.q.copy()
            dq = np.zeros_like(q)
        self._q, self._dq = q, dq
        frame = LiveFrame(self.sent, t, q, dq, bool(sample.finished), bool(sample.stale), err, self.clip)
        self.sent += 1
        return frame

    def _start_next_clip(self, frames: list[LiveFrame]) -> None:
        """The operator's stream started over: close the current clip, start the next at frame 0."""
        if self.sent and self._q is not None:
            frames.append(
                LiveFrame(
                    self.sent,
                    self.sent * self.period,
                    self._q,
                    np.zeros_like(self._q),
                    True,
                    False,
                    float("nan"),
                    self.clip,
                )
            )
        self.clip += 1
        self.sent = 0
        self.t0 = None
        self._paused = False
        if self.recalibrate_on_restart:
            self.request_calibration()

    def _trim(self, now: float) -> None:
        while self._times and now - self._times[0] > 1.0:
            self._times.popleft()
        while len(self._errors) > 100:
            self._errors.popleft()

    # ------------------------------------------------------------ status
    def rate(self, now: float) -> float:
        """Frames per second over the last second."""
        self._trim(now)
        return float(len(self._times))

    def status(self, now: float, extra: str = "") -> str:
        label = f"{self.label}: " if self.label else ""
        if self.ended:
            return f"{label}end_of_file after {self.sent} frames"
        if not self.calibrated:
            got = len(self._gather or [])
            note = f"; {self.calibration_note}" if self.calibration_note else ""
            return (
                f"{label}calibrating ({got}/{self.calibration_frames} poses): operator in the neutral pose, "
                f"arms hanging{note}{extra}"
            )
        stale = self._last_sample is not None and self._last_sample.stale
        ik = max(self._errors) * 1e3 if self._errors else float("nan")
        recal = " | recalibrating" if self._gather is not None else ""
        return (
            f"{label}{self.rate(now):.0f} Hz | ik {ik:.1f} mm | stale: {'yes (holding)' if stale else 'no'} | "
            f"frames {self.sent} | overruns {self.overruns}{recal}{extra} | calibrated: {self.calibration_note}"
        )
