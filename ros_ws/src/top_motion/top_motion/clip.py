"""A motion clip: upper-body joint trajectories at the dataset rate, with their metadata.

Positions (T, J) in rad and velocities (T, J) in rad/s, J = len(joint_names), frames DT apart.
Velocity is the central finite difference of position (one-sided at the two ends), so a
consumer can check one against the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from top_core.errors import InvalidInputError
from top_core.retiming import FRAME_PERIOD

DT = FRAME_PERIOD  # s between frames (100 Hz, the dataset's source rate)
MAX_FRAMES = 1500  # 15 s


@dataclass
class Clip:
    source_id: str  # "M/wipe/test-0003"
    category: str  # "wipe"
    joint_names: tuple[str, ...]
    positions: np.ndarray  # (T, J) rad
    velocities: np.ndarray  # (T, J) rad/s
    metadata: dict = field(default_factory=dict)
    dt: float = DT

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=np.float64)
        self.velocities = np.asarray(self.velocities, dtype=np.float64)
        j = len(self.joint_names)
        if self.positions.ndim != 2 or self.positions.shape[1] != j or self.positions.shape[0] < 2:
            raise InvalidInputError(
                f"clip {self.source_id!r}: positions have shape {self.positions.shape}, expected (T >= 2, {j})"
            )
        if self.velocities.shape != self.positions.shape:
            raise InvalidInputError(
                f"clip {self.source_id!r}: velocities have shape {self.velocities.shape}, "
                f"positions {self.positions.shape}"
            )
        if not (np.all(np.isfinite(self.positions)) and np.all(np.isfinite(self.velocities))):
            raise InvalidInputError(f"clip {self.source_id!r}: positions or velocities contain NaN or inf")

    @property
    def frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def duration(self) -> float:
        """s, from the first to the last frame."""
        return (self.frames - 1) * self.dt


def finite_difference(positions: np.ndarray, dt: float = DT) -> np.ndarray:
    """Central-difference velocity (rad/s) of (T, J) positions; one-sided at the ends."""
    return np.gradient(np.asarray(positions, dtype=np.float64), dt, axis=0)


def motion_statistics(positions: np.ndarray, velocities: np.ndarray, joint_names: tuple[str, ...]) -> dict:
    """Peak and mean joint speed (rad/s) and amplitude (largest range of motion of one joint, rad)."""
    speed = np.abs(velocities)
    t_peak, j_peak = np.unravel_index(int(np.argmax(speed)), speed.shape)
    ranges = positions.max(axis=0) - positions.min(axis=0)
    j_amp = int(np.argmax(ranges))
    return {
        "peak_joint_speed": round(float(speed[t_peak, j_peak]), 4),
        "peak_joint_speed_joint": joint_names[j_peak],
        "mean_joint_speed": round(float(speed.mean()), 4),
        "amplitude": round(float(ranges[j_amp]), 4),
        "amplitude_joint": joint_names[j_amp],
        "range_of_motion": {n: round(float(r), 4) for n, r in zip(joint_names, ranges, strict=True)},
    }
