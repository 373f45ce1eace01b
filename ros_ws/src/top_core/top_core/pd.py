"""The joint-space PD law shared by the simulator, the training environment and any
hardware driver: tau = kp (q_des - q) + kd (dq_des - dq) + tau_ff, clamped to the torque limit.

Evaluated at every physics step from the latest validated command, never once per message.
"""

from __future__ import annotations

import numpy as np


def pd_torque(
    q: np.ndarray,
    dq: np.ndarray,
    q_des: np.ndarray,
    dq_des: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    tau_ff: np.ndarray,
    torque_limit: np.ndarray,
) -> np.ndarray:
    """All arrays (n,) in the same joint order; returns (n,) torques in N m."""
    tau = kp * (q_des - q) + kd * (dq_des - dq) + tau_ff
    # NOTE: minimum/maximum pass NaN through (as np.clip does, at a fraction of its overhead);
    # inputs are validated upstream, and the simulator treats a non-finite state as a fault.
    return np.minimum(np.maximum(tau, -torque_limit), torque_limit)


def servo_ctrl(q_des: np.ndarray, dq_des: np.ndarray, kp: np.ndarray, kd: np.ndarray, tau_ff: np.ndarray) -> np.ndarray:
    """Control input that makes a MuJoCo servo actuator evaluate exactly :func:`pd_torque`.

    A servo with gain kp and bias (0, -kp, -kd) produces kp*ctrl - kp*q - kd*dq, clamped to its
    forcerange. With ctrl = q_des + (kd*dq_des + tau_ff)/kp this is kp(q_des - q) + kd(dq_des - dq)
    + tau_ff, clamped to the torque limit: the same law, evaluated by MuJoCo at every physics step
    (what the training environment uses to step many robots in C threads). Requires kp > 0.
    """
    return q_des + (kd * dq_des + tau_ff) / kp
