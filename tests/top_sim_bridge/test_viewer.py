"""MuJoCo's viewer on the simulator: `--viewer` turns it on in the sim_bridge, a machine without
a display gets one clear error, and with a display (a desktop, or an X server this test can
start) the window opens on the robot and follows the simulation."""

from __future__ import annotations

import os
import time

import pytest

from top_bringup.cli import _maybe_viz, build_parser
from top_bringup.docs import check_parameters
from top_bringup.graph import load_graph, with_viewer
from top_bringup.viewer_shot import crop_to_window, robot_pixels
from top_bringup.xdisplay import any_display, screenshot, xvfb_problem
from top_core.errors import ConfigError
from top_sim_bridge.viewer import LiveViewer, display_problem


def test_the_viewer_flag_turns_on_the_sims_viewer_and_only_there():
    for argv in (["launch", "pipeline", "--viewer"], ["teleop", "--source", "udp", "--viewer"]):
        graph = _maybe_viz(load_graph("pipeline"), build_parser().parse_args(argv))
        (sim,) = [n for n in graph.nodes if n.executable == "sim_bridge"]
        assert sim.parameters["viewer"] is True
        check_parameters(sim.executable, sim.name, sim.parameters)
        assert all("viewer" not in n.parameters for n in graph.nodes if n is not sim)
    assert "viewer" not in load_graph("pipeline").nodes[0].parameters
    no_sim = type(load_graph("pipeline"))(
        name="x", nodes=tuple(n for n in load_graph("pipeline").nodes if n.executable != "sim_bridge")
    )
    with pytest.raises(ConfigError, match="has no sim_bridge node"):
        with_viewer(no_sim)


def test_without_a_display_the_viewer_refuses_naming_what_is_missing(monkeypatch):
    assert display_problem({"DISPLAY": ":1"}) == "" and display_problem({"WAYLAND_DISPLAY": "w"}) == ""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ConfigError, match="neither DISPLAY nor WAYLAND_DISPLAY is set.*xvfb-run.*--viz"):
        LiveViewer(None, None)


@pytest.fixture
def x_display():
    """A display: the desktop's, else an Xvfb this test starts; skipped only where neither exists."""
    if not os.environ.get("DISPLAY") and xvfb_problem():
        pytest.skip(f"no X server: DISPLAY is not set and {xvfb_problem()}")
    with any_display() as display:
        yield display


def _until(predicate, timeout=20.0):
    """predicate()'s first value that is not None or False, polled until ``timeout`` s (the window
    draws in its own thread)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value is not None and value is not False:
            return value
        time.sleep(0.05)
    raise AssertionError(f"not true within {timeout} s")


def test_the_window_opens_shows_the_robot_and_follows_the_simulation(x_display, monkeypatch):
    import mujoco
    import numpy as np

    from top_sim_bridge.config import SimConfig
    from top_sim_bridge.simulator import Simulator

    monkeypatch.setenv("DISPLAY", x_display)
    sim = Simulator(SimConfig(controller="hold"))
    viewer = LiveViewer(sim.model, sim.data, rate=30.0, track_body=sim.robot.base_body)
    try:
        assert viewer.running
        assert viewer.maybe_sync(0.0) and not viewer.maybe_sync(0.01)  # at most 30 syncs per wall second
        for _ in range(50):
            sim.step_control_period()
        assert viewer.maybe_sync(1.0) and viewer.syncs == 2 and viewer.running

        def shot_with_robot():
            viewer.maybe_sync(time.monotonic())  # the tracking camera settles within the first syncs
            img = np.asarray(screenshot(x_display))
            return img if robot_pixels(img) > 3000 else None

        before = _until(shot_with_robot)
        # the robot raising its arms changes what the window shows
        q = sim.data.qpos
        for side in ("left", "right"):
            q[sim.model.joint(f"{side}_shoulder_pitch_joint").qposadr[0]] = -2.5
        mujoco.mj_forward(sim.model, sim.data)
        viewer.maybe_sync(time.monotonic() + 1.0)

        def moved():
            diff = np.abs(np.asarray(screenshot(x_display), dtype=float) - before).max(axis=2)
            return bool((diff > 40).sum() > 500)

        assert _until(moved)
    finally:
        assert viewer.close(), "the viewer's render thread outlived close()"


def test_robot_pixels_and_window_crop_on_a_synthetic_screen():
    import numpy as np

    screen = np.zeros((60, 80, 3), dtype=np.uint8)
    screen[10:40, 5:50] = (30, 60, 110)  # the viewer's blue floor
    assert robot_pixels(screen) == 0
    screen[20:30, 20:30] = (170, 170, 175)  # a silver shell
    assert robot_pixels(screen) == 100
    assert crop_to_window(screen).shape == (30, 45, 3)
