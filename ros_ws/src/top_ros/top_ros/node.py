"""Base class of the TOP nodes: a NodeStatus topic, counted and throttled rejections, and a
``run`` helper that spins a node and always cleans up."""

from __future__ import annotations

import gc
import sys
import time
from collections.abc import Callable, Sequence

import rclpy
import rclpy.exceptions
from rclpy.node import Node

from top_msgs.msg import NodeStatus
from top_ros import qos
from top_ros.lifetime import exit_with_launcher
from top_ros.runtime_options import RuntimeOptions, apply_scheduling


class TopNode(Node):
    def __init__(self, name: str, **kwargs):
        # node_name: the graph's name for this node where no `-r __node:=` remapping can give it
        # (several nodes in one process, see run_group)
        name = kwargs.pop("node_name", name)
        super().__init__(name, **{**RuntimeOptions.from_env().node_kwargs(), **kwargs})
        self._status_pub = self.create_publisher(NodeStatus, "~/status", qos.STATUS)
        self.ready = False
        self.state = "starting"
        self.messages_in = 0
        self.messages_rejected = 0
        self.rejections: dict[str, int] = {}
        self.last_rejection = ""
        self._last_log: dict[str, float] = {}
        # Counters are re-published once a second on the steady clock (sim time may be paused).
        from rclpy.clock import Clock, ClockType

        self._status_timer = self.create_timer(1.0, self.publish_status, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def accept(self) -> None:
        self.messages_in += 1

    def reject(self, topic: str, reason: str, detail: str = "") -> None:
        """Count a rejected input and log it, throttled to once per second per reason."""
        self.messages_rejected += 1
        key = f"{topic}:{reason}"
        self.rejections[key] = self.rejections.get(key, 0) + 1
        self.last_rejection = f"{topic}: {detail or reason}"
        now = time.monotonic()
        if now - self._last_log.get(key, -1e9) >= 1.0:
            self._last_log[key] = now
            self.get_logger().warning(
                f"rejected message on {topic}: {detail or reason} (x{self.rejections[key]} so far)"
            )

    def set_state(self, state: str, ready: bool | None = None) -> None:
        changed = state != self.state or (ready is not None and ready != self.ready)
        self.state = state
        if ready is not None:
            self.ready = ready
        if changed:
            self.publish_status()

    def publish_status(self) -> None:
        msg = NodeStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.node_name = self.get_name()
        msg.ready = self.ready
        msg.state = self.state
        msg.messages_in = self.messages_in
        msg.messages_rejected = self.messages_rejected
        msg.last_rejection = self.last_rejection
        self._status_pub.publish(msg)


def _drain(executor, nodes: list[Node], deadline: float) -> None:
    """Spin until the nodes' drain_progress() stands still for DRAIN_QUIET s, or ``deadline``."""

    def progress() -> int:
        return sum(int(n.drain_progress()) for n in nodes if hasattr(n, "drain_progress"))

    last, quiet_since = progress(), time.monotonic()
    while rclpy.ok() and time.monotonic() < deadline and time.monotonic() - quiet_since < DRAIN_QUIET:
        executor.spin_once(timeout_sec=0.02)
        now = progress()
        if now != last:
            last, quiet_since = now, time.monotonic()


def _executor(options: RuntimeOptions):
    if options.executor == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return rclpy.executors.SingleThreadedExecutor()


def run(factory: Callable[[], Node], args=None) -> int:
    """Build a node, spin it on the executor of TOP_EXECUTOR (runtime_options), clean up on any exit."""
    return run_group([factory], args)


# a drain ends once the nodes' drain_progress() has not moved for this long (s)
DRAIN_QUIET = 0.2


def run_group(factories: Sequence[Callable[[], Node]], args=None) -> int:
    """Build the nodes, spin them on one executor until each is done (or the context shuts down),
    clean up on any exit; the exit code is the first non-zero one of the nodes.

    When a factory has a ``stop_drain`` of ``drain`` > 0 s (a recorder's class), SIGINT and SIGTERM
    do not shut the context down at once: the nodes go on taking the messages already delivered
    to them (their publishers, stopped by the same signal, sent them before they stopped) until
    their ``drain_progress()`` counts stand still for DRAIN_QUIET s, or ``drain`` s have passed,
    and only then are they destroyed. Without it, what a reader starved of CPU had not yet taken
    is lost with the process."""
    options = RuntimeOptions.from_env()
    for warning in apply_scheduling(options):  # before rclpy.init: its threads inherit the policy
        print(f"[{getattr(factories[0], '__name__', 'node')}] warning: {warning}", file=sys.stderr, flush=True)
    stop_requested: list[float] = []
    drain = max(float(getattr(f, "stop_drain", 0.0)) for f in factories)
    if drain > 0.0:
        import signal

        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop_requested.append(time.monotonic()))
    else:
        rclpy.init(args=args if args is not None else sys.argv)
    exit_with_launcher()  # started by the launcher: end with it, even if it is killed outright
    nodes: list[Node] = []
    code = 0
    factory = factories[0]
    try:
        executor = _executor(options)
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        collect_at = None
        if options.gc == "freeze":
            gc.collect()
            gc.freeze()  # what start-up built (models, messages, modules) is never scanned again
            gc.disable()
            collect_at = time.monotonic() + 1.0
        while rclpy.ok() and not all(getattr(n, "done", False) for n in nodes) and not stop_requested:
            executor.spin_once(timeout_sec=0.1)
            if collect_at is not None and time.monotonic() >= collect_at:
                gc.collect(0)  # between callbacks, never inside one
                collect_at = time.monotonic() + 1.0
        if stop_requested:
            _drain(executor, nodes, stop_requested[0] + drain)
    except KeyboardInterrupt:
        pass
    except rclpy.executors.ExternalShutdownException:
        pass
    except Exception as e:  # start-up refusals: a clear message and a non-zero exit
        from top_core.errors import TopError

        if nodes and not rclpy.ok():
            # NOTE: SIGINT shuts the context down from rclpy's signal handler; a callback already
            # running then fails on its next publish ("publisher's context is invalid"). That
            # is the requested stop, not a crash.
            pass
        elif isinstance(e, (TopError, rclpy.exceptions.ParameterException)):
            # a refused parameter (out of range, wrong type) is one line, like our own refusals
            print(f"[{getattr(factory, '__name__', 'node')}] error: {e}", file=sys.stderr, flush=True)
            code = 2
        else:
            raise
    finally:
        for n in nodes:
            n.destroy_node()  # may finish work (a recorder closes its bag) and set exit_code
            code = code or int(getattr(n, "exit_code", 0))
        rclpy.try_shutdown()
    return code
