"""MuJoCo's own viewer on the running simulator, for desktop users (no rclpy).

``LiveViewer(sim)`` opens ``mujoco.viewer.launch_passive`` on the simulator's model and data;
the sim bridge calls ``maybe_sync(now)`` after every control period and the viewer copies the
state at most ``rate`` times a second of wall time. ``sync`` copies, it does not draw (the
viewer's own thread renders), so the physics never waits for the display: lockstep and
realtime pacing are unchanged, and a closed window only stops the syncing.

It needs a display: without ``DISPLAY`` (X11) or ``WAYLAND_DISPLAY`` it refuses with an error
naming what is missing and the alternatives (run under ``xvfb-run``, or watch in Foxglove with
``--viz``).
"""

from __future__ import annotations

import os

from top_core.config import check_range
from top_core.errors import ConfigError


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
    def __init__(self, model, data, rate: float = 30.0):
        check_range("viewer rate", rate, 1.0, 240.0)
        problem = display_problem()
        if problem:
            raise ConfigError(problem)
        import mujoco.viewer

        self.period = 1.0 / rate
        self.syncs = 0
        self._next = -float("inf")
        try:
            self.handle = mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
        except Exception as e:  # GLFW cannot open a window on this display
            raise ConfigError(f"the viewer could not open a window ({type(e).__name__}: {e})") from None

    @property
    def running(self) -> bool:
        return self.handle.is_running()

    def maybe_sync(self, now: float) -> bool:
        """Copy the simulator's state to the window if ``rate`` allows it at wall time ``now``."""
        if now < self._next or not self.handle.is_running():
            return False
        self.handle.sync()
        self.syncs += 1
        self._next = now + self.period
        return True

    def close(self) -> None:
        self.handle.close()
