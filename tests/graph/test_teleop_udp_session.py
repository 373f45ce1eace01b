"""A live UDP operator through the whole teleop graph (`top teleop --source udp --port N`): the
sender streams before the graph listens, the console tells the operator that the node listens
and when calibration is done, and the session stopped with Ctrl-C (SIGINT) writes its
session.json with the calibration result."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from tests.udp_sender import Sender, free_port

pytestmark = pytest.mark.graph
ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def test_a_udp_session_reports_itself_on_the_console_and_in_session_json(tmp_path):
    port = free_port()
    sender = Sender(port)
    sender.start()  # streaming the neutral pose before anyone listens: those datagrams are lost
    bag = tmp_path / "session"
    top = os.path.join(os.path.dirname(sys.executable), "top")
    proc = subprocess.Popen(
        [top, "teleop", "--source", "udp", "--port", str(port), "--controller", "fixed:0.01", "--record", str(bag)],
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
        sender.go()  # the operator moves: the slow reach, then the fast wave
        time.sleep(7.0)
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
