"""A small in-process observer of a running graph (for `top demo`, benchmarks and tests)."""

from __future__ import annotations

import numpy as np

from top_msgs.msg import SimStatus, StabilityState
from top_ros import qos
from top_ros.probe import Probe


class GraphMonitor:
    """Collects /sim/status and /sim/stability in a background executor."""

    def __init__(self, name: str = "top_monitor"):
        self.status: list[SimStatus] = []
        self.stability: list[StabilityState] = []
        self._probe = Probe(name, spin_timeout=0.05)
        node = self._probe.node
        node.create_subscription(SimStatus, "/sim/status", self.status.append, qos.CONTROL)
        node.create_subscription(StabilityState, "/sim/stability", self.stability.append, qos.CONTROL)

    def close(self) -> None:
        self._probe.close()

    def wait_for(self, predicate, timeout: float) -> bool:
        return self._probe.wait_until(lambda: predicate(self), timeout, poll=0.02)

    def summary(self) -> dict:
        st = self.status[-1] if self.status else None
        d = np.array([m.zml_distance for m in self.stability if m.zmp_valid])
        inside = np.array([m.zmp_inside for m in self.stability])
        return {
            "sim_time_s": round(st.sim_time, 3) if st else 0.0,
            "episode": st.episode_id if st else 0,
            "fallen": bool(any(s.fallen for s in self.status)),
            "watchdog_state": st.watchdog_state if st else -1,
            "rejected_commands": (
                st.rejected_non_finite
                + st.rejected_unknown_joint
                + st.rejected_length_mismatch
                + st.rejected_out_of_range
            )
            if st
            else 0,
            "mujoco_warnings": st.mujoco_warnings if st else 0,
            "zml_distance_mean_m": round(float(d.mean()), 4) if len(d) else float("nan"),
            "zml_distance_min_m": round(float(d.min()), 4) if len(d) else float("nan"),
            "zmp_inside_share": round(float(inside.mean()), 4) if len(inside) else 0.0,
            "status_messages": len(self.status),
        }
