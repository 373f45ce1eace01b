#!/usr/bin/env python3
"""A stand-in node for launcher tests: behaviour chosen by the `behaviour` parameter."""

import signal
import sys
import time

import rclpy

from top_ros.node import TopNode, run


class Fake(TopNode):
    def __init__(self):
        super().__init__("fake")
        self.declare_parameter("behaviour", "ready")
        self.declare_parameter("use_sim_time_dummy", False)
        b = self.get_parameter("behaviour").value
        self.done = False
        self.exit_code = 0
        if b == "crash_at_start":
            raise SystemExit(3)
        if b == "ignore_sigint":
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        if b != "never_ready":
            self.set_state("running", ready=True)
        if b == "die_after_ready":
            self._started = time.monotonic()
            self._seen_at = None
            self.create_timer(0.05, self._die)

    def _die(self):
        # "after ready" means after the launcher can have seen it: 0.3 s after its status
        # subscription matched (discovery can take longer than that on a loaded machine), or
        # after 3 s when nobody subscribes (a restarted node: the launcher no longer listens)
        now = time.monotonic()
        if self._seen_at is None and self._status_pub.get_subscription_count() > 0:
            self._seen_at = now
        if (self._seen_at is not None and now - self._seen_at >= 0.3) or now - self._started >= 3.0:
            self.done = True
            self.exit_code = 4


if __name__ == "__main__":
    rclpy.logging.set_logger_level("fake", rclpy.logging.LoggingSeverity.WARN)
    sys.exit(run(Fake))
