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
            self._was_subscribed = False
            self.create_timer(0.05, self._die)

    def _die(self):
        # "after ready" means after the launcher has seen it: the launcher drops its status
        # subscription once every node's ready was observed, so die when the subscription that
        # was there has gone (a fixed delay after matching raced the launcher on a loaded CI
        # machine). A node nobody ever subscribed to (a restart: the launcher no longer
        # listens; or a match and unmatch shorter than one timer tick) dies after 5 s.
        subscribed = self._status_pub.get_subscription_count() > 0
        self._was_subscribed |= subscribed
        timed_out = not self._was_subscribed and time.monotonic() - self._started >= 5.0
        if (self._was_subscribed and not subscribed) or timed_out:
            self.done = True
            self.exit_code = 4


if __name__ == "__main__":
    rclpy.logging.set_logger_level("fake", rclpy.logging.LoggingSeverity.WARN)
    sys.exit(run(Fake))
