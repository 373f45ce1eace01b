"""Small clips and bags for the top_motion tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from top_core.robots import get_robot
from top_motion.bag import write_clips
from top_motion.clip import DT, Clip, finite_difference

ROBOT = get_robot()
UPPER = ROBOT.upper_joint_names
REST = np.asarray(ROBOT.default_positions[ROBOT.upper_indices], dtype=np.float64)


def sine_clip(
    source_id: str, frames: int, amplitude: float = 0.2, freq: float = 0.5, names: tuple[str, ...] = UPPER
) -> Clip:
    """A smooth clip around the rest pose (source_id 'SET/category/name')."""
    t = np.arange(frames) * DT
    p = (
        REST[None, : len(names)]
        + amplitude * np.sin(2 * np.pi * freq * t)[:, None] * np.linspace(0.3, 1.0, len(names))[None, :]
    )
    return Clip(
        source_id=source_id,
        category=source_id.split("/")[1],
        joint_names=names,
        positions=p,
        velocities=finite_difference(p),
        metadata={"note": "test"},
    )


def small_bag(path: Path, lengths=(120, 80)) -> Path:
    clips = [sine_clip(f"X/test/{i:02d}", n) for i, n in enumerate(lengths)]
    write_clips(path, clips, dataset={"set": "X"})
    return path
