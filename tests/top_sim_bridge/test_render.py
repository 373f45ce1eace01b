"""Offscreen video of a run (MUJOCO_GL=egl, software rendering here)."""

import os

import imageio_ffmpeg
import numpy as np

from top_sim_bridge.config import SimConfig
from top_sim_bridge.render import VideoRecorder
from top_sim_bridge.simulator import Simulator


def test_video_recorder_writes_a_playable_mp4(tmp_path):
    os.environ.setdefault("MUJOCO_GL", "egl")
    sim = Simulator(SimConfig(controller="hold"))
    path = tmp_path / "run.mp4"
    rec = VideoRecorder(sim, str(path), fps=10, width=160, height=120)
    for _ in range(25):  # 0.5 s of sim time at 10 frames per sim second: t = 0.02, 0.1, ..., 0.5
        sim.step_control_period()
        rec.maybe_capture()
    assert rec.close() == str(path)
    assert not (tmp_path / "run.mp4.partial.mp4").exists()
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(120, 160, 3) for f in reader]
    assert meta["size"] == (160, 120) and len(frames) == 6
    assert frames[0].std() > 5  # an image of the robot, not a blank buffer


def test_a_run_without_frames_leaves_no_file(tmp_path):
    os.environ.setdefault("MUJOCO_GL", "egl")
    sim = Simulator(SimConfig(controller="hold"))
    rec = VideoRecorder(sim, str(tmp_path / "none.mp4"), fps=10, width=160, height=120)
    assert rec.close() == "" and list(tmp_path.iterdir()) == []
