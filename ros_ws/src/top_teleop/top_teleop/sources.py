"""What every pose source gives the teleop node: the newest pose, held when stale (no rclpy).

Sources (file player, UDP bridge, keyboard, the /teleop/human_pose subscription) differ in
how poses arrive; they all answer ``poll(now)`` with a :class:`PoseSample`. A live source
that has not delivered a pose for ``stale_timeout`` seconds is *stale*: it keeps returning
its last pose (the robot holds where it is) with ``stale=True``, and the node says so in its
status. Times are seconds on the caller's steady clock (``time.monotonic()``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from top_core.config import check_range
from top_teleop.keypoints import Pose


@dataclass(frozen=True)
class PoseSample:
    pose: Pose | None  # newest pose (None: nothing received yet)
    stale: bool  # True when the pose is older than the source's stale timeout
    seq: int  # increases with every new pose (unchanged while holding)
    finished: bool = False  # a file source past its end (not looping)
    stream: int = 0  # increases when the operator's stream starts over (a restarted sender)


class PoseSource(Protocol):
    def poll(self, now: float) -> PoseSample: ...

    def close(self) -> None: ...


class LatestPose:
    """Holds the newest pose and its arrival time; stale after ``stale_timeout`` s without one."""

    def __init__(self, stale_timeout: float = 0.5):
        check_range("stale_timeout", stale_timeout, 0.001, 60.0)
        self.stale_timeout = float(stale_timeout)
        self.pose: Pose | None = None
        self.received_at = -float("inf")
        self.seq = 0
        self.stream = 0

    def update(self, pose: Pose, now: float, stream: int | None = None) -> None:
        self.pose = pose
        self.received_at = float(now)
        self.seq += 1
        if stream is not None:
            self.stream = int(stream)

    def age(self, now: float) -> float:
        return float(now) - self.received_at

    def sample(self, now: float) -> PoseSample:
        # NOTE: written so that a NaN clock reads as stale, never as fresh.
        fresh = self.pose is not None and self.age(now) <= self.stale_timeout
        return PoseSample(self.pose, not fresh, self.seq, stream=self.stream)

    def poll(self, now: float) -> PoseSample:
        return self.sample(now)

    def close(self) -> None:
        pass
