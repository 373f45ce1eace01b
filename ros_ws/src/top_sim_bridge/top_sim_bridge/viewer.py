"""MuJoCo's own viewer on the running simulator, for desktop users (no rclpy).

``LiveViewer(model, data)`` opens ``mujoco.viewer.launch_passive`` on a copy of the simulator's
state; the sim bridge calls ``maybe_sync(now)`` after every control period and the state is
handed over at most ``rate`` times a second of wall time. Handing over is a copy of qpos and
qvel; the window's own threads compute the copy's kinematics and draw it, so the physics never
waits for a frame: lockstep results are unchanged, and a closed window only stops the updates.
What drawing costs is CPU time (a software renderer takes a core's share; ``make bench``).

It needs a display: without ``DISPLAY`` (X11) or ``WAYLAND_DISPLAY`` it refuses with an error
naming what is missing and the alternatives (run under ``xvfb-run``, or watch in Foxglove with
``--viz``).
"""

from __future__ import annotations

import os
import threading
import time

from top_core.config import check_range
from top_core.errors import ConfigError
from top_core.scheduling import normal_scheduling

TRACK_SETTLE_S = 3.0  # s after the first frame during which the tracking camera is (re)applied


def display_problem(env: dict | None = None) -> str:
    """Why no window can open here ('' when a display is set)."""
    env = os.environ if env is None else env
    if env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return ""
    return (
        "the viewer needs a display and neither DISPLAY nor WAYLAND_DISPLAY is set; run on a desktop, "
        "under `xvfb-run`, or watch the robot in Foxglove instead (--viz)"
    )


class LiveViewer:
    """The viewer on a copy of the simulator's state. ``maybe_sync`` only copies qpos, qvel and
    time into a staging buffer (microseconds); a thread of the viewer's own brings the copy's
    kinematics up to date and hands it to the window (``Handle.sync``, which waits while the
    window draws a frame: about 0.1 s with a software renderer). The physics never waits for a
    frame, and the window never reads the simulator's data while it is being stepped."""

    def __init__(self, model, data, rate: float = 30.0, track_body: str | None = None):
        check_range("viewer rate", rate, 1.0, 240.0)
        problem = display_problem()
        if problem:
            raise ConfigError(problem)
        import mujoco
        import mujoco.viewer

        self.period = 1.0 / rate
        self.syncs = 0  # state copies handed over by maybe_sync
        self.frames = 0  # of them, the ones the window received (it may skip while it draws)
        self._next = -float("inf")
        self._model, self._source = model, data
        self._shadow = mujoco.MjData(model)
        self._staged = (data.qpos.copy(), data.qvel.copy(), [data.time])
        self._shadow.qpos[:], self._shadow.qvel[:] = data.qpos, data.qvel
        self._staged_lock = threading.Lock()
        self._pending = threading.Event()
        self._closing = threading.Event()
        before = set(threading.enumerate())
        # the window's threads run on the normal scheduler even in a SCHED_FIFO sim process: a
        # software renderer drawing at real-time priority would take the cores the control loop needs
        with normal_scheduling():
            try:
                self.handle = mujoco.viewer.launch_passive(model, self._shadow, show_left_ui=False, show_right_ui=False)
            except Exception as e:  # GLFW cannot open a window on this display
                raise ConfigError(f"the viewer could not open a window ({type(e).__name__}: {e})") from None
        # the window's render thread (launch_passive does not return it): close() joins it, so
        # nothing is left talking to the display once the viewer is closed
        self._threads = [t for t in threading.enumerate() if t not in before]
        self._track_id = model.body(track_body).id if track_body is not None else None
        self._track_deadline = float("inf")  # set at the first frame, when the viewer starts drawing
        self._syncer = threading.Thread(target=self._sync_loop, name="viewer_sync", daemon=True)
        with normal_scheduling():
            self._syncer.start()
        self._threads.append(self._syncer)

    def _stage(self) -> None:
        q, v, t = self._staged
        q[:], v[:] = self._source.qpos, self._source.qvel
        t[0] = self._source.time

    def _sync_loop(self) -> None:
        import mujoco

        while not self._closing.is_set():
            if not self._pending.wait(0.1):
                continue
            self._pending.clear()
            with self._staged_lock:
                q, v, t = self._staged
                self._shadow.qpos[:], self._shadow.qvel[:] = q, v
                self._shadow.time = t[0]
            mujoco.mj_kinematics(self._model, self._shadow)
            if not self.handle.is_running():
                return
            self.handle.sync()
            if self._track_id is not None:
                if self.frames == 0:
                    self._track_deadline = time.monotonic() + TRACK_SETTLE_S
                self._track()
            self.frames += 1

    def _track(self) -> None:
        """A camera that follows the tracked body from the robot's front left, the whole robot in
        view. The viewer resets its camera once, when its thread first draws the model (some
        time after the first frame); the camera is set again at frames until it has stayed ours,
        for the first TRACK_SETTLE_S seconds after the first frame only, so that a user's own
        camera choice stands."""
        import mujoco

        if time.monotonic() > self._track_deadline:
            return
        tracking = int(mujoco.mjtCamera.mjCAMERA_TRACKING)
        with self.handle.lock():
            cam = self.handle.cam
            if int(cam.type) == tracking and cam.trackbodyid == self._track_id:
                return
            cam.type = tracking
            cam.trackbodyid = self._track_id
            cam.distance, cam.azimuth, cam.elevation = 2.4, 150.0, -12.0
        self.handle.sync()

    @property
    def running(self) -> bool:
        return self.handle.is_running()

    def maybe_sync(self, now: float) -> bool:
        """Hand the simulator's state to the window if ``rate`` allows it at wall time ``now``."""
        if now < self._next or not self.handle.is_running():
            return False
        with self._staged_lock:
            self._stage()
        self._pending.set()
        self.syncs += 1
        self._next = now + self.period
        return True

    def close(self, timeout: float = 5.0) -> bool:
        """Close the window and wait for its threads; False if one outlived ``timeout``."""
        self._closing.set()
        self.handle.close()
        deadline = time.monotonic() + timeout
        for t in self._threads:
            t.join(max(0.0, deadline - time.monotonic()))
        if any(t.is_alive() for t in self._threads):
            return False
        # GLFW keeps its display connection open until glfw.terminate, which mujoco.viewer leaves to
        # atexit: a display gone by then (an Xvfb stopped first) makes Xlib end the process with
        # status 1. Closed here, the next viewer initialises GLFW again.
        import glfw

        glfw.terminate()
        return True
