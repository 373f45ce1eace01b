"""How a node process runs, chosen by environment variables so that a graph (or a benchmark)
can switch a lever for every node it starts without touching a graph file (no rclpy here):

- ``TOP_EXECUTOR``: ``events`` (the default: ``rclpy.experimental.EventsExecutor``, callbacks
  dispatched from rcl events instead of a wait-set rebuilt every spin) or ``single`` (rclpy's
  SingleThreadedExecutor). On the full realtime TOP graph ``events`` lowers the
  state-to-command latency (docs/bench_levers.md); before real-time scheduling it was what let
  the scripted realtime teleop session stand in both modes, where ``single`` missed 24-41
  deadlines and fell. (The
  EventsExecutor queues one timer event per period that elapsed during an overrunning callback;
  the realtime sim skips those, see top_sim_bridge.pacing.)
- ``TOP_GC``: ``auto`` (Python's collector as it comes, the default) or ``freeze``: after the
  node is built, everything alive is moved out of the collector's reach (``gc.freeze``) and
  automatic collection is off; the young generation is collected between callbacks at most once
  a second, never inside one.
- ``TOP_ROS_SERVICES``: ``on`` (default) or ``off``: no parameter services and no /rosout
  publisher (the nodes' parameters are read once at start-up, from the launcher's file).
- ``TOP_RT_PRIORITY``: ``0`` (default, the normal scheduler) or 1-98: the process runs under
  SCHED_FIFO at that priority; ``TOP_CPUS``: a comma-separated list of the cores it may run on
  (empty: any). The launcher sets both per process from the graph file's ``rt_priority`` and
  ``cpus`` (top_bringup.graph.NodeSpec); :func:`apply_scheduling` applies them before rclpy
  starts its threads, which inherit them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

from top_core.errors import ConfigError, UnknownNameError

EXECUTORS = ("single", "events")
GC_MODES = ("auto", "freeze")
SWITCH = ("on", "off")


@dataclass(frozen=True)
class RuntimeOptions:
    executor: str = "events"
    gc: str = "auto"
    ros_services: bool = True
    rt_priority: int = 0
    cpus: tuple[int, ...] = ()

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
        rt = (env.get("TOP_RT_PRIORITY", "0") or "0").strip()
        if not rt.isdigit() or not 0 <= int(rt) <= 98:
            raise ConfigError(f"TOP_RT_PRIORITY={rt!r}: expected an integer in [0, 98] (0: no SCHED_FIFO)")
        cpus_text = (env.get("TOP_CPUS", "") or "").strip()
        parts = [p.strip() for p in cpus_text.split(",")] if cpus_text else []
        if any(not p.isdigit() for p in parts):
            raise ConfigError(f"TOP_CPUS={cpus_text!r}: expected comma-separated core numbers, e.g. '0,1'")
        return cls(
            executor=executor,
            gc=gc,
            ros_services=services == "on",
            rt_priority=int(rt),
            cpus=tuple(int(p) for p in parts),
        )

    def node_kwargs(self) -> dict:
        """Keyword arguments of rclpy's Node for these options."""
        if self.ros_services:
            return {}
        return {"start_parameter_services": False, "enable_rosout": False}


def apply_scheduling(options: RuntimeOptions, pid: int = 0) -> list[str]:
    """Apply ``options``' CPU affinity and SCHED_FIFO priority to process ``pid`` (0: this one);
    the warnings for what this machine does not permit (the process then runs as it was)."""
    warnings = []
    if options.cpus:
        have = sorted(os.sched_getaffinity(pid))
        cores = sorted(set(options.cpus) & set(have))
        if not cores:
            warnings.append(f"cpus {list(options.cpus)}: none is available (this process may use {have}); ignored")
        else:
            if len(cores) < len(set(options.cpus)):
                warnings.append(f"cpus {list(options.cpus)}: only {cores} of them are available; using those")
            os.sched_setaffinity(pid, cores)
    if options.rt_priority:
        try:
            os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(options.rt_priority))
        except PermissionError:
            warnings.append(
                f"SCHED_FIFO priority {options.rt_priority} is not permitted here (needs CAP_SYS_NICE or an "
                "rtprio limit, `ulimit -r`): running on the normal scheduler, a realtime graph may miss more deadlines"
            )
    return warnings
