"""One episode's log, tick by tick, for both evaluators (the fast in-process one and the ROS
graph's): the measured robot as the caller saw it, and beside it the fixed-root execution of the
same target (the reference hand poses of a pinned-base kinematic twin placed where the robot's base
started, so a perfect, balanced tracker scores zero hand error)."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from top_core.retiming import FRAME_PERIOD
from top_core.robots.description import RobotDescription
from top_core.rotations import projected_gravity
from top_policies.evaluation.metrics import EpisodeLog
from top_sim_bridge.config import SimConfig
from top_sim_bridge.simulator import Simulator

# control ticks played past the clip's last frame before an episode counts as completed (0.5 s at
# the 50 Hz control rate): a fall while the robot settles still fails the clip
SETTLE_TICKS = 25


class EpisodeRecorder:
    """Builds the :class:`EpisodeLog` of one clip of ``n_frames`` source frames.

    ``base_start`` is where the robot's base started (world, m), or a callable giving it, read at
    the first recorded tick (a pinned base's position is known only once the simulator has run).
    ``twin``: the pinned-base simulator to reuse across episodes (default: a new one).
    """

    def __init__(
        self,
        robot: RobotDescription,
        source_id: str,
        n_frames: int,
        control_period: float,
        base_start: np.ndarray | Callable[[], np.ndarray],
        twin: Simulator | None = None,
    ):
        self.robot = robot
        self._ref = twin if twin is not None else Simulator(SimConfig(fixed_base=True))
        self._base_start = base_start
        self._offset: np.ndarray | None = None
        self.log = EpisodeLog(source_id, (n_frames - 1) * FRAME_PERIOD, control_period, *[[] for _ in range(12)])
        self._settled = 0

    def record(
        self,
        t: float,
        q: np.ndarray,
        target_upper: np.ndarray,
        leg_command: np.ndarray,
        hand_pos: np.ndarray,
        hand_rot: np.ndarray,
        base_quat: np.ndarray,
        zml: float,
        zmp_inside: bool,
        applied_dt: float,
    ) -> None:
        """One tick: the measured state after the command for ``target_upper`` (hand poses (2, 3)
        and (2, 3, 3) in the world; ``base_quat`` w, x, y, z)."""
        ref, log = self._ref, self.log
        ref.data.qpos[ref.robot_model.qpos_idx] = np.concatenate([self.robot.default_positions[:12], target_upper])
        mujoco.mj_kinematics(ref.model, ref.data)
        if self._offset is None:
            start = self._base_start() if callable(self._base_start) else self._base_start
            self._offset = np.asarray(start, dtype=np.float64) - ref.data.xpos[ref.robot_model.base_body]
        log.t.append(t)
        log.q.append(q)
        log.target_upper.append(target_upper)
        log.leg_command.append(leg_command)
        log.hand_pos.append(hand_pos)
        log.hand_rot.append(hand_rot)
        log.ref_hand_pos.append(ref.data.site_xpos[ref.robot_model.hand_sites] + self._offset)
        log.ref_hand_rot.append(ref.data.site_xmat[ref.robot_model.hand_sites].reshape(2, 3, 3).copy())
        log.gravity_xy.append(projected_gravity(base_quat)[:2])
        log.zml.append(zml)
        log.zmp_inside.append(zmp_inside)
        log.applied_dt.append(applied_dt)

    def fell(self, t: float) -> None:
        self.log.fell_at = t

    def motion_complete(self, t: float) -> bool:
        """A tick at ``t`` played past the last frame; True once the robot has settled
        :data:`SETTLE_TICKS` such ticks (the episode is over and completed)."""
        if self.log.complete_at is None:
            self.log.complete_at = t
        self._settled += 1
        if self._settled >= SETTLE_TICKS:
            self.log.completed = True
            return True
        return False
