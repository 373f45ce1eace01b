"""How a node process runs, chosen by environment variables so that a graph (or a benchmark)
can switch a lever for every node it starts without touching a graph file (no rclpy here):

- ``TOP_EXECUTOR``: ``events`` (the default: ``rclpy.experimental.EventsExecutor``, callbacks
  dispatched from rcl events instead of a wait-set rebuilt every spin) or ``single`` (rclpy's
  SingleThreadedExecutor). On the full realtime TOP graph ``events`` roughly halves the
  state-to-command latency (docs/bench_levers.md), and the scripted realtime teleop session
  stands in both modes with no missed deadline, where ``single`` misses 24-41 and falls. (The
  EventsExecutor queues one timer event per period that elapsed during an overrunning callback;
  the realtime sim skips those, see top_sim_bridge.pacing.)
- ``TOP_GC``: ``auto`` (Python's collector as it comes, the default) or ``freeze``: after the
  node is built, everything alive is moved out of the collector's reach (``gc.freeze``) and
  automatic collection is off; the young generation is collected between callbacks at most once
  a second, never inside one.
- ``TOP_ROS_SERVICES``: ``on`` (default) or ``off``: no parameter services and no /rosout
  publisher (the nodes' parameters are read once at start-up, from the launcher's file).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

from top_core.errors import UnknownNameError

EXECUTORS = ("single", "events")
GC_MODES = ("auto", "freeze")
SWITCH = ("on", "off")


@dataclass(frozen=True)
class RuntimeOptions:
    executor: str = "events"
    gc: str = "auto"
    ros_services: bool = True

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> RuntimeOptions:
        env = os.environ if env is None else env
        executor = env.get("TOP_EXECUTOR", "events") or "events"
        gc = env.get("TOP_GC", "auto") or "auto"
        services = env.get("TOP_ROS_SERVICES", "on") or "on"
        if executor not in EXECUTORS:
            raise UnknownNameError("TOP_EXECUTOR", executor, EXECUTORS)
        if gc not in GC_MODES:
            raise UnknownNameError("TOP_GC", gc, GC_MODES)
        if services not in SWITCH:
            raise UnknownNameError("TOP_ROS_SERVICES", services, SWITCH)
        return cls(executor=executor, gc=gc, ros_services=services == "on")

    def node_kwargs(self) -> dict:
        """Keyword arguments of rclpy's Node for these options."""
        if self.ros_services:
            return {}
        return {"start_parameter_services": False, "enable_rosout": False}
