"""Offscreen video of a run (MUJOCO_GL=egl: software Mesa here, about 0.1 s a frame, so
frames are captured at a reduced rate: ``fps`` frames per sim second)."""

from __future__ import annotations

import os

import mujoco
import numpy as np


class VideoRecorder:
    def __init__(self, sim, path: str, fps: float = 10.0, width: int = 480, height: int = 360):
        # NOTE: MuJoCo reads MUJOCO_GL when it is imported; headless runs must export MUJOCO_GL=egl
        # before that (the launcher, the Makefile and the tests do).
        self.sim = sim
        self.path = path
        self.fps = fps
        # NOTE: ffmpeg is started here, before the renderer, and fed frame by frame. Buffering
        # the frames and spawning ffmpeg at the end failed with ENOMEM (fork) after an 80 s run
        # with the software EGL context open; streaming also keeps memory flat.
        import imageio_ffmpeg

        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self._tmp = path + ".partial.mp4"
        self._writer = imageio_ffmpeg.write_frames(
            self._tmp, (width, height), fps=fps, codec="libx264", quality=7, macro_block_size=8
        )
        self._writer.send(None)
        self.renderer = mujoco.Renderer(sim.model, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = sim.robot_model.base_body
        self.camera.distance = 2.8
        self.camera.azimuth = 140.0
        self.camera.elevation = -15.0
        self.frames = 0
        self._next = 0.0

    def reset(self) -> None:
        self._next = 0.0

    def maybe_capture(self) -> None:
        if self.sim.time + 1e-9 < self._next:
            return
        self._next += 1.0 / self.fps
        self.renderer.update_scene(self.sim.data, camera=self.camera)
        self._writer.send(np.ascontiguousarray(self.renderer.render()))
        self.frames += 1

    def close(self) -> str:
        """Finish the MP4 (written to a .partial file and renamed, so a crash leaves no
        half-written video); no frames: no file."""
        self.renderer.close()
        self._writer.close()
        if not self.frames:
            if os.path.exists(self._tmp):
                os.remove(self._tmp)
            return ""
        os.replace(self._tmp, self.path)
        return self.path


def _checked_poses(times, qpos, nq: int) -> tuple[np.ndarray, np.ndarray]:
    times, qpos = np.asarray(times, dtype=float), np.asarray(qpos, dtype=float)
    if times.ndim != 1 or qpos.ndim != 2 or qpos.shape != (times.shape[0], nq):
        raise ValueError(f"replay poses: times {times.shape} and qpos {qpos.shape} must be (n,) and (n, {nq})")
    if not (np.isfinite(times).all() and np.isfinite(qpos).all()):
        raise ValueError("replay poses: times and qpos must be finite")
    return times, qpos


def render_poses(
    times: np.ndarray, qpos: np.ndarray, path: str, fps: float = 10.0, width: int = 480, height: int = 360
) -> str:
    """MP4 of a kinematic replay: full MuJoCo ``qpos`` rows (base position, w-x-y-z base
    quaternion, joints in model order) at sim ``times``, ``fps`` frames per sim second."""
    from top_sim_bridge.config import SimConfig
    from top_sim_bridge.simulator import Simulator

    sim = Simulator(SimConfig())
    times, qpos = _checked_poses(times, qpos, sim.model.nq)
    rec = VideoRecorder(sim, path, fps=fps, width=width, height=height)
    try:
        for t, q in zip(times, qpos, strict=True):
            sim.data.time = t
            sim.data.qpos[:] = q
            mujoco.mj_kinematics(sim.model, sim.data)
            rec.maybe_capture()
    finally:
        out = rec.close()
    return out


def render_poses_in_subprocess(
    times: np.ndarray, qpos: np.ndarray, path: str, fps: float = 10.0, timeout: float = 1800.0
) -> str:
    """``render_poses`` in a fresh interpreter, so the EGL context and its mappings never live in
    the caller. With the replay in process, the demo's forks after a long TOP run (ffmpeg, the
    next graph's nodes) failed with ENOMEM; with it here they start (the demo process is at
    ~35 GB virtual after the run either way, before any rendering).
    Bad poses raise ValueError here, before the child starts; a failing child raises OSError
    naming the video and the child's last output."""
    import subprocess
    import sys
    import tempfile

    from top_sim_bridge.config import SimConfig
    from top_sim_bridge.simulator import Simulator

    times, qpos = _checked_poses(times, qpos, Simulator(SimConfig()).model.nq)
    with tempfile.TemporaryDirectory(prefix="top_replay_") as tmp:
        poses = os.path.join(tmp, "poses.npz")
        np.savez(poses, times=times, qpos=qpos)
        env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
        proc = subprocess.run(
            [sys.executable, "-m", "top_sim_bridge.render", poses, path, "--fps", str(fps)],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            check=False,
        )
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-10:])
        raise OSError(f"video {path}: the replay renderer exited with code {proc.returncode}:\n{tail}")
    return proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="render an MP4 from a replay .npz (times, qpos)")
    ap.add_argument("poses")
    ap.add_argument("video")
    ap.add_argument("--fps", type=float, default=10.0)
    args = ap.parse_args(argv)
    with np.load(args.poses) as f:
        times, qpos = f["times"], f["qpos"]
    try:
        print(render_poses(times, qpos, args.video, fps=args.fps), flush=True)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
