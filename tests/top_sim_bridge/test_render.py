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


def test_replay_in_a_child_process_writes_the_video_and_refuses_bad_poses(tmp_path):
    import pytest

    from top_sim_bridge.render import render_poses_in_subprocess

    sim = Simulator(SimConfig(controller="hold"))
    q0 = sim.robot_model.default_qpos()
    times = np.arange(0, 0.5, 0.02)  # 25 poses over 0.5 s of sim time at 10 frames per sim second
    qpos = np.repeat(q0[None], len(times), axis=0)
    qpos[:, sim.robot_model.qpos_idx[13]] = np.linspace(0.0, -1.5, len(times))  # an arm moves
    path = tmp_path / "replay.mp4"
    assert render_poses_in_subprocess(times, qpos, str(path), fps=10) == str(path)
    frames = list(imageio_ffmpeg.read_frames(str(path)))[1:]
    assert len(frames) == 5  # captured at t = 0, 0.1, 0.2, 0.3, 0.4
    assert frames[0] != frames[-1]
    with pytest.raises(ValueError, match=r"qpos \(25, 3\) must be \(n,\) and \(n, 34\)"):
        render_poses_in_subprocess(times, qpos[:, :3], str(tmp_path / "bad.mp4"))
    nan = qpos.copy()
    nan[3, 0] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        render_poses_in_subprocess(times, nan, str(tmp_path / "nan.mp4"))
    # a child that fails (here: no such directory for ffmpeg's output) is reported with its output
    with pytest.raises(OSError, match=r"video .*missing.mp4: the replay renderer exited with code"):
        render_poses_in_subprocess(times, qpos, "/proc/missing/missing.mp4")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["replay.mp4"]  # nothing half-written
