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
        self._writer = imageio_ffmpeg.write_frames(self._tmp, (width, height), fps=fps, codec="libx264",
                                                   quality=7, macro_block_size=8)
        self._writer.send(None)
        self.renderer = mujoco.Renderer(sim.model, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = sim.rm.base_body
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
