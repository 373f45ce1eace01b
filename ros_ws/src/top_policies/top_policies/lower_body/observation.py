"""The lower-body policy's observation: one builder shared by the training environment and the
lower_body_policy node, so the two cannot drift apart (a test feeds both the same state).

Layout (all float32), per step:
  proprio (72)  = q - q_default (27), 0.1 dq (27), projected gravity (3), 0.25 base angular
                  velocity (3, base frame), last leg action (12)
  goal (36)     = base orientation 6D (6), upper target - upper default (15), 0.1 upper target velocity (15)
  latent (64)   = VAE latent z of the reference (omitted in the "w/o motion prior" ablation)
  history (H*72)= the previous H proprio vectors, oldest first
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from top_core.robots.description import RobotDescription
from top_core.rotations import quat_wxyz_to_matrix

DQ_SCALE = 0.1
ANG_VEL_SCALE = 0.25
NUM_LEG_ACTIONS = 12


def projected_gravity_batch(quat_wxyz: np.ndarray) -> np.ndarray:
    """(B, 4) w,x,y,z -> (B, 3) gravity direction in the base frame."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    # third row of R (world z in base coordinates) negated: R^T [0, 0, -1]
    return -np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)


@dataclass(frozen=True)
class ObservationLayout:
    num_joints: int
    num_upper: int
    latent_dim: int
    history: int

    @property
    def proprio_dim(self) -> int:
        return 2 * self.num_joints + 6 + NUM_LEG_ACTIONS

    @property
    def goal_dim(self) -> int:
        return 6 + 2 * self.num_upper

    @property
    def dim(self) -> int:
        return self.proprio_dim * (1 + self.history) + self.goal_dim + self.latent_dim

    def describe(self) -> dict:
        return {
            "proprio": [
                "q - q_default",
                f"{DQ_SCALE} dq",
                "projected_gravity",
                f"{ANG_VEL_SCALE} base_ang_vel",
                "last_leg_action",
            ],
            "goal": ["base_orientation_6d", "upper_target - upper_default", f"{DQ_SCALE} upper_target_velocity"],
            "latent_dim": self.latent_dim,
            "history": self.history,
            "dim": self.dim,
            "order": ["proprio", "goal", "latent", "history (oldest first)"],
        }


class ObservationBuilder:
    def __init__(self, robot: RobotDescription, batch: int = 1, history: int = 4, latent_dim: int = 64):
        self.robot = robot
        self.layout = ObservationLayout(robot.num_joints, len(robot.upper_joint_names), latent_dim, history)
        self.batch = batch
        self._q0 = robot.default_positions
        self._q0_upper = robot.default_positions[robot.upper_indices]
        self._hist = np.zeros((batch, history, self.layout.proprio_dim), dtype=np.float32)
        self._primed = np.zeros(batch, dtype=bool)

    def reset(self, which: np.ndarray | None = None) -> None:
        """Forget the history of the given batch rows (all when None)."""
        if which is None:
            self._primed[:] = False
        else:
            self._primed[which] = False

    def proprio(self, q, dq, gravity, ang_vel, last_action) -> np.ndarray:
        """q, dq (B, 27) control order; gravity (B, 3) projected gravity (see projected_gravity_batch);
        ang_vel (B, 3) base frame (the IMU gyro); last_action (B, 12)."""
        q = np.atleast_2d(q)
        return np.concatenate(
            [
                q - self._q0,
                DQ_SCALE * np.atleast_2d(dq),
                np.atleast_2d(gravity),
                ANG_VEL_SCALE * np.atleast_2d(ang_vel),
                np.atleast_2d(last_action),
            ],
            axis=1,
        ).astype(np.float32)

    def build(self, proprio: np.ndarray, goal_orientation_6d, goal_q, goal_dq, latent=None) -> np.ndarray:
        """(B, dim) observation from this step's proprio vector (:meth:`proprio`) and the goal;
        pushes the proprio frame into the history afterwards."""
        p = np.atleast_2d(proprio)
        # A fresh row starts with its history filled by the current frame (no zeros from nowhere).
        fresh = ~self._primed
        if fresh.any():
            self._hist[fresh] = p[fresh, None, :]
            self._primed[fresh] = True
        goal = np.concatenate(
            [
                np.atleast_2d(goal_orientation_6d),
                np.atleast_2d(goal_q) - self._q0_upper,
                DQ_SCALE * np.atleast_2d(goal_dq),
            ],
            axis=1,
        ).astype(np.float32)
        parts = [p, goal]
        if self.layout.latent_dim:
            parts.append(np.atleast_2d(latent).astype(np.float32))
        parts.append(self._hist.reshape(self.batch, -1))
        obs = np.concatenate(parts, axis=1)
        if self.layout.history:
            self._hist[:, :-1] = self._hist[:, 1:]
            self._hist[:, -1] = p
        return obs


def leg_targets(robot: RobotDescription, action: np.ndarray, action_scale: float) -> np.ndarray:
    """Action -> leg position targets: offsets from the default pose, clamped to the joint limits."""
    a = np.atleast_2d(action)
    idx = robot.leg_indices
    return np.clip(robot.default_positions[idx] + action_scale * a, robot.lower_limits[idx], robot.upper_limits[idx])


def base_rotation_6d(quat_wxyz: np.ndarray) -> np.ndarray:
    r = quat_wxyz_to_matrix(quat_wxyz)
    return np.concatenate([r[:, 0], r[:, 1]])
