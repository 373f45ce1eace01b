"""A live UDP operator through the whole teleop graph (`top teleop --source udp --port N --viz`):
the sender streams before the graph listens, the console tells the operator that the node
listens and when calibration is done, the Foxglove stream of the session serves every advertised
channel (the operator's status included), and the session stopped with Ctrl-C (SIGINT) writes
its session.json with the calibration result."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from tests.graph.foxglove_client import FoxgloveClient
from tests.graph.test_viz import CHANNELS
from tests.udp_sender import Sender, free_port

pytestmark = pytest.mark.graph
ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def test_a_udp_session_reports_itself_on_the_console_and_in_session_json(tmp_path):
    port = free_port()
    with socket.socket() as s:  # a free TCP port for the Foxglove server
        s.bind(("127.0.0.1", 0))
        viz_port = s.getsockname()[1]
    sender = Sender(port)
    sender.start()  # streaming the neutral pose before anyone listens: those datagrams are lost
    bag = tmp_path / "session"
    top = os.path.join(os.path.dirname(sys.executable), "top")
    proc = subprocess.Popen(
        [top, "teleop", "--source", "udp", "--port", str(port), "--controller", "fixed:0.01", "--record", str(bag)]
        + ["--viz", "--viz-port", str(viz_port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()

    def wait_for(text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not any(text in line for line in list(lines)):
            assert proc.poll() is None, "top teleop exited early:\n" + "".join(lines[-40:])
            assert time.monotonic() < deadline, f"no {text!r} on the console:\n" + "".join(lines[-40:])
            time.sleep(0.1)

    try:
        wait_for(f"listening for operator datagrams on udp 127.0.0.1:{port}", 120)
        wait_for("calibrated (", 60)  # from the neutral poses that arrived once the port was open
        wait_for("[launch] all", 60)
        with FoxgloveClient(f"ws://127.0.0.1:{viz_port}") as client:
            client.wait(lambda: set(CHANNELS) <= set(client.channels), 30, "the advertised channels")
            client.subscribe(CHANNELS)
            sender.go()  # the operator moves: the slow reach, then the fast wave
            t_end = time.monotonic() + 7.0
            while time.monotonic() < t_end:
                client.pump(0.1)
        proc.send_signal(signal.SIGINT)  # the operator ends the session with Ctrl-C
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
        sender.close()
    reader.join(timeout=5)
    text = "".join(lines)
    assert code == 0, text[-4000:]
    with open(bag / "session.json", encoding="utf-8") as f:
        summary = json.load(f)
    assert summary["reference_reached_robot"] and summary["stood_throughout"], summary
    assert summary["calibration"]["calibrated"] is True and "upper" in summary["calibration"]["note"], summary
    assert summary["operator_time_executed"] > 3.0 and summary["dt_fastest_2s_mean"] is not None, summary
    assert "[teleop] written to" in text
    silent = [c for c in CHANNELS if not client.messages.get(c)]
    assert not silent, f"channels that sent nothing during the session: {silent}"
    assert any("calibrated: " in m.message for m in client.messages["/operator/status"])
