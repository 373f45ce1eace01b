"""A node the launcher started ends with the launcher, even when the launcher is killed outright."""

import os
import signal
import subprocess
import sys
import time

import pytest

from top_core.errors import ConfigError
from top_ros.lifetime import LAUNCHER_PID, exit_with_launcher

CHILD = """
import os, signal, sys, time
from top_ros.lifetime import exit_with_launcher
signal.signal(signal.SIGTERM, lambda *_: (print("SIGTERM", flush=True), sys.exit(0)))
exit_with_launcher(poll_s=0.05)
print("watching", os.environ.get("TOP_LAUNCHER_PID"), flush=True)
time.sleep(60)
"""

MIDDLE = """
import os, subprocess, sys
env = dict(os.environ, TOP_LAUNCHER_PID=str(os.getpid()))
child = subprocess.Popen([sys.executable, "-c", sys.argv[1]], env=env, stdout=open(sys.argv[2], "w"),
                         start_new_session=True)
print(child.pid, flush=True)
os.kill(os.getpid(), 9)  # the launcher killed outright, before it could stop its node
"""


def test_a_node_sends_itself_sigterm_once_its_launcher_is_gone(tmp_path):
    out = tmp_path / "child.txt"
    mid = subprocess.run([sys.executable, "-c", MIDDLE, CHILD, str(out)], capture_output=True, text=True, timeout=30)
    assert mid.returncode == -signal.SIGKILL
    pid = int(mid.stdout.split()[0])
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and "SIGTERM" not in out.read_text():
        time.sleep(0.05)
    text = out.read_text()
    assert "SIGTERM" in text, text
    # it printed None: the variable is not passed on to what the node starts
    assert "watching None" in text
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _running(pid):
        time.sleep(0.05)
    assert not _running(pid)


def _running(pid: int) -> bool:
    """Alive and not a zombie (an orphan's exit is reaped by whatever adopted it, maybe never)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_no_launcher_no_watch_and_a_bad_value_is_named():
    assert exit_with_launcher({}) is None
    with pytest.raises(ConfigError, match=f"{LAUNCHER_PID}='x'"):
        exit_with_launcher({LAUNCHER_PID: "x"})
    t = exit_with_launcher({LAUNCHER_PID: str(os.getppid())}, poll_s=0.01)  # our parent lives on
    time.sleep(0.05)
    assert t.is_alive()
    t.stop.set()
