"""State-to-command latency of a running graph, two ways:

- :class:`StateToCommandLatency`, seen from a probe node: the wall time from the arrival of a
  /joint_states message to the arrival of the leg /joint_command that answers it (the lower
  body's command, stamped like the state it answers); the probe's own scheduling is in it.
- :func:`answer_latency_summary`, measured by the sim where the loop closes
  (``SimStatus.answer_latency``: publishing a state to the command that completes its answer).
"""

from __future__ import annotations

import time

import numpy as np


class StateToCommandLatency:
    def __init__(self, node, leg_names, keep: int = 10_000):
        from sensor_msgs.msg import JointState

        from top_msgs.msg import JointCommand
        from top_ros import qos

        self._legs = set(leg_names)
        self._seen: dict[int, float] = {}
        self._keep = keep
        self.latencies: list[float] = []  # seconds, in arrival order
        self.first_state: tuple[float, float] | None = None  # (sim s, wall s) of the first state heard
        self.last_state: tuple[float, float] | None = None
        node.create_subscription(JointState, "/joint_states", self._on_state, qos.OBSERVE)
        node.create_subscription(JointCommand, "/joint_command", self._on_command, qos.OBSERVE)

    def _on_state(self, m) -> None:
        from top_ros.conversions import stamp_to_ns

        ns = stamp_to_ns(m.header.stamp)
        if ns in self._seen:
            return
        now = time.perf_counter()
        self._seen[ns] = now
        if len(self._seen) > self._keep:  # states nobody answered (a fall, a stop) must not pile up
            for old in sorted(self._seen)[: len(self._seen) - self._keep]:
                del self._seen[old]
        if self.first_state is None:
            self.first_state = (ns * 1e-9, now)
        self.last_state = (ns * 1e-9, now)

    def _on_command(self, m) -> None:
        from top_ros.conversions import stamp_to_ns

        if not m.joint_names or not set(m.joint_names) <= self._legs:  # the lower body's command names the legs
            return
        sent = self._seen.pop(stamp_to_ns(m.header.stamp), None)
        if sent is not None:
            self.latencies.append(time.perf_counter() - sent)

    def summary(self) -> dict:
        """samples, p50_ms, p99_ms, max_ms (NaN without samples)."""
        return _ms_summary(np.array(self.latencies) * 1e3)


def _ms_summary(ms: np.ndarray) -> dict:
    """samples, p50_ms, p99_ms, max_ms of latencies ``ms`` (NaN without samples)."""
    nan = float("nan")
    return {
        "samples": int(ms.size),
        "p50_ms": float(np.percentile(ms, 50)) if ms.size else nan,
        "p99_ms": float(np.percentile(ms, 99)) if ms.size else nan,
        "max_ms": float(ms.max()) if ms.size else nan,
    }


def answer_latency_summary(statuses) -> dict:
    """samples, p50_ms, p99_ms, max_ms and unanswered (ticks whose state was not answered in full
    before the next) of the sim's ``answer_latency`` over ``statuses`` (SimStatus messages; the
    first one, of the state before any answer, is not counted)."""
    values = np.array([s.answer_latency for s in list(statuses)[1:]], dtype=float)
    answered = values[values >= 0.0] * 1e3
    return {**_ms_summary(answered), "unanswered": int(values.size - answered.size)}
