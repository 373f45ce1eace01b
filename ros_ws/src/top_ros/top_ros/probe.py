"""An rclpy node in a context of its own, for code that observes or drives a running graph from
its own process: the launcher's readiness wait, the graph evaluator, benchmarks, `top demo`'s
monitor and the topic-level tests.

    with Probe("my_probe") as probe:                    # background spin (default)
        probe.node.create_subscription(...)
        probe.wait_until(lambda: got, timeout=30.0)      # False on timeout

    probe = Probe("bench", background=False)            # the caller spins: probe.spin_once(0.01)

Its own :class:`rclpy.Context` keeps it independent of the global context (a test process or
`top demo` may hold several probes, and nodes of the caller's own). In background mode one
daemon thread spins a SingleThreadedExecutor; :attr:`lock` is held around every spin, so a
caller that must not race the callbacks (create a subscription mid-run, read a dict the
callbacks fill) can hold it briefly.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor


class Probe:
    def __init__(self, name: str, *, background: bool = True, spin_timeout: float = 0.02):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self._spin_timeout = spin_timeout
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if background:
            self._thread = threading.Thread(target=self._spin, name=f"{name}_spin", daemon=True)
            self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            with self.lock:
                self.executor.spin_once(timeout_sec=self._spin_timeout)

    def spin_once(self, timeout_sec: float) -> None:
        """Run at most one callback (for a probe without a background thread)."""
        if self._thread is not None:
            raise RuntimeError(f"probe {self.node.get_name()!r} spins in the background; do not spin it as well")
        self.executor.spin_once(timeout_sec=timeout_sec)

    def wait_until(self, predicate: Callable[[], bool], timeout: float, poll: float = 0.01) -> bool:
        """Whether ``predicate()`` became true within ``timeout`` s (spun here when not in background)."""
        deadline = time.monotonic() + timeout
        while True:
            if predicate():
                return True
            if time.monotonic() >= deadline:
                return False
            if self._thread is None:
                self.executor.spin_once(timeout_sec=poll)
            else:
                time.sleep(poll)

    def close(self) -> None:
        """Stop the spin thread, destroy the node and shut the context down (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.ctx.ok():
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.ctx)

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
