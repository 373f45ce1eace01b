"""Keyboard mode: the jog logic, and its terminal app driven in a real terminal under tmux."""

import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from top_teleop.keyboard import KeyboardJog
from top_teleop.keypoints import REQUIRED

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_jog_moves_the_active_hand_and_stays_reachable():
    jog = KeyboardJog(step=0.02)
    start = {s: t.copy() for s, t in jog.targets.items()}
    assert jog.handle("w") == "left +x"
    np.testing.assert_allclose(jog.targets["left"] - start["left"], [0.02, 0, 0], atol=1e-12)
    assert jog.handle("\t") == "active right" and jog.handle("e") == "right -z"
    np.testing.assert_allclose(jog.targets["right"] - start["right"], [0, 0, -0.02], atol=1e-12)
    assert jog.handle("?") is None
    for _ in range(200):  # far beyond reach: pulled onto the shell
        jog.handle("d")
    sk = jog.skeleton
    reach = np.linalg.norm(jog.targets["right"] - sk.shoulder("right", jog.yaw))
    assert reach <= (sk.upper_arm + sk.forearm) + 1e-9
    pose = jog.pose()
    assert set(REQUIRED) <= set(pose.names)
    np.testing.assert_allclose(pose.position("right_wrist"), jog.targets["right"], atol=1e-9)
    for seg, length in (("shoulder", sk.upper_arm), ("wrist", sk.forearm)):
        other = "elbow"
        d = np.linalg.norm(pose.position(f"right_{seg}") - pose.position(f"right_{other}"))
        assert d == pytest.approx(length)
    assert jog.handle("z") == "yaw +0.05" and jog.handle("+") == "step 0.040"
    assert jog.handle("r") == "reset"
    assert jog.yaw == 0.0 and jog.step == 0.02 and jog.active == "left"
    np.testing.assert_allclose(jog.targets["left"], start["left"])


def test_terminal_app_refuses_without_a_tty():
    r = subprocess.run(
        [sys.executable, "-m", "top_teleop.keyboard"],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert r.returncode == 2 and "needs a terminal" in r.stderr


TARGETS = re.compile(r"targets active=(\w+) step=([\d.]+) yaw=([-+\d.]+) left=(\S+) right=(\S+)")


class Tmux:
    def __init__(self, name: str):
        self.sock = f"top-teleop-test-{os.getpid()}"
        self.name = name

    def run(self, *args, check=True) -> str:
        r = subprocess.run(["tmux", "-L", self.sock, *args], capture_output=True, text=True, timeout=20)
        if check and r.returncode != 0:
            raise AssertionError(f"tmux {args}: {r.stderr}")
        return r.stdout

    def screen(self) -> str:
        return self.run("capture-pane", "-p", "-J", "-S", "-200", "-t", self.name)

    def wait(self, cond, timeout=60.0) -> str:
        deadline = time.monotonic() + timeout
        text = ""
        while time.monotonic() < deadline:
            text = self.screen()
            if cond(text):
                return text
            time.sleep(0.05)  # polling the pane for a condition, not waiting a fixed time
        raise AssertionError(f"condition not met; screen:\n{text}")

    def targets(self, text: str) -> list[tuple]:
        out = []
        for m in TARGETS.finditer(text):
            out.append(
                (
                    m.group(1),
                    float(m.group(2)),
                    float(m.group(3)),
                    np.array([float(x) for x in m.group(4).split(",")]),
                    np.array([float(x) for x in m.group(5).split(",")]),
                )
            )
        return out


def test_keyboard_app_in_a_real_terminal():
    tm = Tmux("kb")
    cmd = (
        f"cd {ROOT} && {sys.executable} -m top_teleop.keyboard --print-targets; echo EXIT=$?; "
        "stty -a | tr ' ;' '\\n\\n' | grep -x -- '-*icanon'; sleep 120"
    )
    tm.run("new-session", "-d", "-s", tm.name, "-x", "200", "-y", "60", cmd)
    try:
        text = tm.wait(lambda t: "ready:" in t and len(tm.targets(t)) == 1)
        first = tm.targets(text)[0]
        assert first[0] == "left"

        def after(n):
            return tm.wait(lambda t: len(tm.targets(t)) >= n)

        tm.run("send-keys", "-t", tm.name, "w", "w", "w")
        rows = tm.targets(after(4))
        np.testing.assert_allclose(rows[3][3] - first[3], [0.06, 0.0, 0.0], atol=2e-3)
        np.testing.assert_allclose(rows[3][4], first[4], atol=1e-9)  # the other hand stays
        tm.run("send-keys", "-t", tm.name, "Tab", "q", "q", "a")
        rows = tm.targets(after(8))
        assert rows[4][0] == "right"
        np.testing.assert_allclose(rows[7][4] - first[4], [0.0, 0.02, 0.04], atol=2e-3)
        tm.run("send-keys", "-t", tm.name, "r")
        rows = tm.targets(after(9))
        assert rows[8][0] == "left"
        np.testing.assert_allclose(rows[8][3], first[3], atol=1e-9)
        np.testing.assert_allclose(rows[8][4], first[4], atol=1e-9)
        tm.run("send-keys", "-t", tm.name, "x")
        text = tm.wait(lambda t: "EXIT=" in t and "icanon" in t)
        assert "bye" in text and "EXIT=0" in text
        assert re.search(r"^icanon$", text, re.M), "terminal not restored to canonical mode:\n" + text
    finally:
        tm.run("kill-server", check=False)
