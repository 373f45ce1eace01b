"""Base class of the TOP nodes: a NodeStatus topic, counted and throttled rejections, and a
``run`` helper that spins a node and always cleans up."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import rclpy
import rclpy.exceptions
from rclpy.node import Node

from top_msgs.msg import NodeStatus
from top_ros import qos


class TopNode(Node):
    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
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


def run(factory: Callable[[], Node], args=None) -> int:
    """Build a node, spin it on a SingleThreadedExecutor, clean up on any exit."""
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    code = 0
    try:
        node = factory()
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not getattr(node, "done", False):
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    except rclpy.executors.ExternalShutdownException:
        pass
    except Exception as e:  # start-up refusals: a clear message and a non-zero exit
        from top_core.errors import TopError

        if node is not None and not rclpy.ok():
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
        if node is not None:
            node.destroy_node()  # may finish work (a recorder closes its bag) and set exit_code
            code = code or int(getattr(node, "exit_code", 0))
        rclpy.try_shutdown()
    return code
