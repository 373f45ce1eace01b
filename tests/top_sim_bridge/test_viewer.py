"""MuJoCo's viewer on the simulator: `--viewer` turns it on in the sim_bridge, a machine without
a display gets one clear error, and with a display (a desktop, or an X server this test can
start) the window opens on the robot and follows the simulation."""

from __future__ import annotations

import os
import shutil
import subprocess
import time

import pytest

from top_bringup.cli import _maybe_viz, build_parser
from top_bringup.docs import check_parameters
from top_bringup.graph import load_graph, with_viewer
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
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("no X server: DISPLAY is not set and there is no Xvfb binary to start one")
    proc = subprocess.Popen([xvfb, ":97", "-screen", "0", "1280x720x24", "-nolisten", "tcp"])
    time.sleep(0.5)
    try:
        yield ":97"
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_the_window_opens_and_follows_the_simulation(x_display, monkeypatch):
    from top_sim_bridge.config import SimConfig
    from top_sim_bridge.simulator import Simulator

    monkeypatch.setenv("DISPLAY", x_display)
    sim = Simulator(SimConfig(controller="hold"))
    viewer = LiveViewer(sim.model, sim.data, rate=30.0)
    try:
        assert viewer.running
        first = viewer.maybe_sync(0.0)
        assert first and not viewer.maybe_sync(0.01)  # at most 30 syncs per wall second
        for _ in range(50):
            sim.step_control_period()
        assert viewer.maybe_sync(1.0) and viewer.syncs == 2 and viewer.running
    finally:
        viewer.close()
