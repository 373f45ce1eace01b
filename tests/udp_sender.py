"""A scripted live operator for the tests: a thread streaming the recorded `fast_wave` operator
as the documented JSON datagrams at 100 Hz (tests/top_teleop/test_udp_session.py in one process,
tests/graph/test_teleop_udp_session.py through `top teleop --source udp`)."""

from __future__ import annotations

import socket
import threading
import time

from top_teleop.sample_motion import fast_wave
from top_teleop.udp_bridge import send_pose

RATE = 100.0


class Sender(threading.Thread):
    """Streams the recording at 100 Hz: its first (neutral) pose until ``go()``, then the motion;
    ``restart()`` sets its clock back to 0, ``silence()`` stops sending, ``speak()`` resumes."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.rec = fast_wave(duration=20.0)
        self.address = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent = 0
        self._t0: float | None = None
        self._quiet = threading.Event()
        self._halt = threading.Event()

    def go(self) -> None:
        self._t0 = time.monotonic()

    def restart(self) -> None:
        self._t0 = time.monotonic()

    def silence(self) -> None:
        self._quiet.set()

    def speak(self) -> None:
        self._quiet.clear()

    def run(self) -> None:
        next_at = time.monotonic()
        while not self._halt.is_set():
            if not self._quiet.is_set():
                t = 0.0 if self._t0 is None else min(time.monotonic() - self._t0, self.rec.duration)
                try:
                    send_pose(self.rec.pose_at(t).with_time(t), self.address, self.sock)
                    self.sent += 1
                except OSError:  # nobody listening yet (ICMP port unreachable): the datagram is lost
                    pass
            # one pose per period; a sender thread that ran late (GIL, load) does not send the
            # missed ones in a burst, as a tracker app would not
            next_at = max(next_at + 1.0 / RATE, time.monotonic())
            time.sleep(max(0.0, next_at - time.monotonic()))

    def close(self) -> None:
        self._halt.set()
        self.join(timeout=2.0)
        self.sock.close()


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
