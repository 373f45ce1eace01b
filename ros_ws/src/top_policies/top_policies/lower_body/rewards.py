"""Reward terms of the lower-body policy: one small named function each, weighted in
:class:`top_policies.lower_body.config.RewardWeights`. Every function takes a
:class:`RewardInputs` batch and returns (B,) values before weighting.

The paper's terms, and how each is read: velocities are of the base in the world frame, the
projected gravity g in the base frame; "feet contact" 1(F_z >= 5 N) is read from the foot's
height (within ``CONTACT_HEIGHT`` of where it started: the batched rollout returns state and
sensors, not contact forces), counted per foot; "feet slip" is that contact times the square root
of the foot's speed, per foot, and its table weight (+0.2) is read as a penalty; DoF velocity
is of the leg joints (the upper body's velocity is the reference's, not the policy's).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from top_policies.lower_body.config import RewardWeights


@dataclass
class RewardInputs:
    base_height: np.ndarray  # (B,) m
    nominal_height: float  # m
    projected_gravity: np.ndarray  # (B, 3)
    base_lin_vel: np.ndarray  # (B, 3) world frame
    base_ang_vel: np.ndarray  # (B, 3) base frame
    feet_vel: np.ndarray  # (B, 2, 3) world frame
    feet_height: np.ndarray  # (B, 2) m above their initial height
    leg_q: np.ndarray  # (B, 12)
    leg_q_default: np.ndarray  # (12,)
    action: np.ndarray  # (B, 12)
    last_action: np.ndarray  # (B, 12)
    leg_qacc: np.ndarray  # (B, 12) rad/s^2
    leg_torque: np.ndarray  # (B, 12) N m
    fallen: np.ndarray  # (B,) bool
    prev_base_lin_vel: np.ndarray | None = None  # (B, 3) at the previous tick
    prev_action: np.ndarray | None = None  # (B, 12) a_{t-2}
    leg_dq: np.ndarray | None = None  # (B, 12) rad/s


CONTACT_HEIGHT = 0.005  # m above the foot's starting height: in contact


def lin_vel_xy(x: RewardInputs) -> np.ndarray:
    return np.exp(-4.0 * np.sum(np.square(x.base_lin_vel[:, :2]), axis=1))


def lin_vel_z(x: RewardInputs) -> np.ndarray:
    return np.square(x.base_lin_vel[:, 2])


def ang_vel_xy(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.base_ang_vel[:, :2]), axis=1)


def orientation(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.projected_gravity[:, :2]), axis=1)


def base_acc(x: RewardInputs) -> np.ndarray:
    return np.exp(-3.0 * np.linalg.norm(x.base_lin_vel - x.prev_base_lin_vel, axis=1))


def stand_still(x: RewardInputs) -> np.ndarray:
    return np.exp(-10.0 * np.linalg.norm(x.leg_q - x.leg_q_default, axis=1))


def _contact(x: RewardInputs) -> np.ndarray:
    return x.feet_height < CONTACT_HEIGHT


def feet_contact(x: RewardInputs) -> np.ndarray:
    return np.sum(_contact(x), axis=1).astype(np.float64)


def feet_contact_slip(x: RewardInputs) -> np.ndarray:
    return np.sum(_contact(x) * np.sqrt(np.linalg.norm(x.feet_vel, axis=2)), axis=1)


def action_acc(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.action + x.prev_action - 2.0 * x.last_action), axis=1)


def dof_vel(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.leg_dq), axis=1)


def alive(x: RewardInputs) -> np.ndarray:
    return np.ones_like(x.base_height)


def base_height(x: RewardInputs) -> np.ndarray:
    return np.exp(-np.square((x.base_height - x.nominal_height) / 0.05))


def upright(x: RewardInputs) -> np.ndarray:
    """exp(-|g_xy|^2 / 0.01): 1 upright, ~0.37 at 0.1 rad tilt (the E_g the paper reports)."""
    return np.exp(-np.sum(np.square(x.projected_gravity[:, :2]), axis=1) / 0.01)


def base_lin_vel(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.base_lin_vel[:, :2]), axis=1)


def base_ang_vel(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.base_ang_vel), axis=1)


def feet_slip(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.feet_vel[:, :, :2]), axis=(1, 2))


def feet_air(x: RewardInputs) -> np.ndarray:
    """Number of feet lifted more than 2 cm: standing manipulation keeps both feet down."""
    return np.sum(x.feet_height > 0.02, axis=1).astype(np.float64)


def leg_deviation(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.leg_q - x.leg_q_default), axis=1)


def action_rate(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.action - x.last_action), axis=1)


def joint_acc(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.leg_qacc), axis=1)


def torque(x: RewardInputs) -> np.ndarray:
    return np.sum(np.square(x.leg_torque), axis=1)


def termination(x: RewardInputs) -> np.ndarray:
    return x.fallen.astype(np.float64)


TERMS = {f.name: globals()[f.name] for f in fields(RewardWeights)}


def compute(x: RewardInputs, weights: RewardWeights) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Total reward (B,) and each weighted term (for logging)."""
    parts = {name: getattr(weights, name) * fn(x) for name, fn in TERMS.items() if getattr(weights, name) != 0.0}
    total = np.sum(np.stack(list(parts.values())), axis=0)
    return total, parts
