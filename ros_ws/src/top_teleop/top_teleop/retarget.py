"""Real-time retargeting of operator keypoints to the robot's 15 upper joints (no rclpy).

Pipeline, once per source frame (100 Hz):

1. **Torso.** The operator's torso yaw is the heading of the shoulder line (left minus right
   shoulder, horizontal part); the robot's waist yaw follows it (``waist_gain``), within limits.
   Operator lean (pitch/roll) is not mapped: the G1's waist roll/pitch are locked.
2. **Arms, in the torso frame.** Each operator segment (shoulder -> elbow, elbow -> wrist) is
   rotated into the operator's torso frame (yaw only) and scaled by the calibrated ratio of
   the robot's segment length to the operator's, then chained from the robot's shoulder in the
   robot's torso frame: elbow and wrist targets with the robot's proportions, reach-clamped.
   The robot's points are measured from the MuJoCo model: elbow = elbow body origin, wrist =
   origin of the wrist-pitch joint's body, shoulder = the functional shoulder centre (the
   centre of the sphere the elbow sweeps, fitted over the shoulder joints' range).
3. **Hand.** With a calibrated hand (or wrist) orientation, the hand site's orientation follows
   the operator's, through the offset seen in the neutral pose. Without one, a hand keypoint
   gives a pointing direction (wrist -> hand site). Without either, the wrists keep their rest
   posture.
4. **IK.** mink differential IK with the daqp QP solver (``top_teleop.arm_ik``), warm-started
   from the previous solution: weighted wrist position (1), elbow position, hand orientation or
   pointing tasks, a small posture task; joint limits (shrunk by ``limit_margin``), joint
   velocity limits over the frame, and a minimum distance between the arms and the torso
   (``collision_distance``) as QP constraints. The waist is set directly (step 1); the IK
   solves both arms below a fixed torso.
5. **Filter.** Exponential smoothing (``smoothing_time``), then a velocity bound
   (``velocity_scale`` x the robot's joint velocity limits, ramped up over the first
   ``start_ramp_time`` after a reset); the velocity output is the exponentially smoothed
   finite difference of the filtered positions. The filter starts at the rest pose.

Calibration: the operator stands in the neutral pose (arms hanging beside the body, like the
robot's rest pose) for at least one frame. Segment lengths are pose-independent; the hand
orientation offsets assume the neutral pose matches the robot's rest pose.

Frames and units: operator keypoints in the operator frame (top_teleop.keypoints); robot
points in the model's world frame (base standing in the default pose); m, rad, s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from top_core.config import check_range
from top_core.errors import ConfigError, InvalidInputError, UnknownNameError
from top_core.robots import RobotDescription
from top_core.rotations import quat_wxyz_to_matrix, xyzw_to_wxyz
from top_motion.kinematics import UpperBodyKinematics
from top_teleop.arm_ik import ArmIK
from top_teleop.keypoints import SIDES, Pose
from top_teleop.skeleton import rot_z

SEGMENT_RANGE = (0.08, 0.8)  # m: an operator segment outside this is a tracking error


@dataclass(frozen=True)
class RetargetConfig:
    waist_gain: float = 1.0  # robot waist yaw per rad of operator torso yaw (0: waist fixed)
    elbow_weight: float = 0.3  # elbow position task, relative to the wrist's 1
    orientation_weight: float = 0.1  # m of wrist error worth one rad of hand orientation error
    pointing_weight: float = 0.1  # hand pointing (unit vector error), same scale
    posture_weight: float = 0.01  # pull of every joint to its rest angle (redundancy only)
    wrist_posture_weight: float = 0.2  # pull of the wrists to rest when the pose gives no hand direction
    damping: float = 0.01  # IK step damping (m)
    iterations: int = 4  # most IK iterations per frame (warm-started: 2-3 reach 0.1 mm)
    step_tolerance: float = 1e-3  # rad: stop when the largest joint update is below this
    limit_margin: float = 0.05  # rad inside the joint limits
    collision_distance: float = 0.01  # m the IK keeps between each arm's collision geoms and the torso's
    collision_detection_distance: float = 0.05  # m: geom pairs closer than this are constrained
    smoothing_time: float = 0.03  # s, exponential smoothing of the IK solution (0: off)
    velocity_smoothing_time: float = 0.04  # s, smoothing of the finite-difference velocity (0: off)
    velocity_scale: float = 0.5  # fraction of the robot's joint velocity limits the output may use
    start_ramp_time: float = 1.0  # s after reset() over which that bound ramps up from 5 %

    def __post_init__(self):
        check_range("waist_gain", self.waist_gain, 0.0, 2.0)
        for name in ("elbow_weight", "orientation_weight", "pointing_weight", "posture_weight", "wrist_posture_weight"):
            check_range(name, getattr(self, name), 0.0, 10.0)
        check_range("damping", self.damping, 1e-6, 1.0)
        check_range("iterations", self.iterations, 1, 1000)
        check_range("step_tolerance", self.step_tolerance, 0.0, 0.1)
        check_range("limit_margin", self.limit_margin, 0.0, 0.3)
        check_range("collision_distance", self.collision_distance, 0.0, 0.1)
        check_range(
            "collision_detection_distance", self.collision_detection_distance, self.collision_distance + 1e-3, 0.2
        )
        check_range("smoothing_time", self.smoothing_time, 0.0, 2.0)
        check_range("velocity_smoothing_time", self.velocity_smoothing_time, 0.0, 2.0)
        check_range("velocity_scale", self.velocity_scale, 0.01, 1.0)
        check_range("start_ramp_time", self.start_ramp_time, 0.0, 10.0)


# the neutral pose, as calibration accepts it: each arm hanging (upper arm and forearm within
# these angles of straight down) and still (its wrist within NEUTRAL_SPREAD of its median over the
# calibration poses). Scales measured on a raised or moving arm would be wrong for the session.
NEUTRAL_UPPER_ARM_MAX = np.radians(35.0)
NEUTRAL_FOREARM_MAX = np.radians(45.0)
NEUTRAL_SPREAD = 0.08  # m


def _angle_from_down(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1)
    return np.arccos(np.clip(-v[:, 2] / np.maximum(n, 1e-9), -1.0, 1.0))


def _check_neutral(side: str, shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray) -> None:
    """Raise InvalidInputError unless every pose has the ``side`` arm hanging and still."""
    for name, a, b, limit in (
        ("upper arm", shoulder, elbow, NEUTRAL_UPPER_ARM_MAX),
        ("forearm", elbow, wrist, NEUTRAL_FOREARM_MAX),
    ):
        worst = float(np.max(_angle_from_down(b - a)))
        if worst > limit:
            raise InvalidInputError(
                f"calibration: the {side} {name} is {np.degrees(worst):.0f} deg from hanging straight down "
                f"(at most {np.degrees(limit):.0f}): not the neutral pose; stand with the arms hanging and "
                "calibrate again"
            )
    spread = float(np.max(np.linalg.norm(wrist - np.median(wrist, axis=0), axis=1)))
    if spread > NEUTRAL_SPREAD:
        raise InvalidInputError(
            f"calibration: the {side} wrist moved {spread:.3f} m during calibration (at most "
            f"{NEUTRAL_SPREAD} m): hold the neutral pose still and calibrate again"
        )


@dataclass(frozen=True)
class Calibration:
    """Operator-to-robot scales per side (left, right) and optional hand orientation offsets."""

    upper_arm_scale: np.ndarray  # (2,) robot / operator shoulder-elbow length
    forearm_scale: np.ndarray  # (2,) robot / operator elbow-wrist length
    operator_upper_arm: np.ndarray  # (2,) m
    operator_forearm: np.ndarray  # (2,) m
    hand_offsets: tuple  # per side: (3, 3) operator-hand -> robot-hand rotation, or None

    def describe(self) -> str:
        return ", ".join(
            f"{s}: upper {self.operator_upper_arm[i]:.3f} m x{self.upper_arm_scale[i]:.2f}, "
            f"fore {self.operator_forearm[i]:.3f} m x{self.forearm_scale[i]:.2f}"
            f"{', hand orientation' if self.hand_offsets[i] is not None else ''}"
            for i, s in enumerate(SIDES)
        )


@dataclass(frozen=True)
class ArmTargets:
    """Targets of one frame in the robot's torso frame (before the waist is applied)."""

    waist: float  # rad, commanded waist yaw
    elbow: np.ndarray  # (2, 3)
    wrist: np.ndarray  # (2, 3)
    hand_rotation: tuple  # per side (3, 3) or None
    hand_direction: tuple  # per side (3,) unit or None


@dataclass(frozen=True)
class IKSolution:
    q: np.ndarray  # (15,) rad, robot.upper_joint_names order
    wrist_error: float  # m, largest wrist position error of the two arms
    hand_error: float  # rad (orientation) or unit-vector error (pointing), largest
    iterations: int


@dataclass(frozen=True)
class RetargetResult:
    q: np.ndarray  # (15,) rad, filtered: what is published
    dq: np.ndarray  # (15,) rad/s, smoothed finite difference of q
    ik: IKSolution  # the unfiltered solve of this frame


def _quat_xyzw_matrix(q: np.ndarray) -> np.ndarray:
    return quat_wxyz_to_matrix(xyzw_to_wxyz(q))


def torso_yaw(pose: Pose) -> float:
    """Heading (rad) of the operator's shoulder line about z: 0 when the shoulders face +x."""
    y = pose.position("left_shoulder") - pose.position("right_shoulder")
    if not np.hypot(y[0], y[1]) > 1e-3:
        raise InvalidInputError("left and right shoulder coincide in the horizontal plane: no torso heading")
    return float(np.arctan2(-y[0], y[1]))


def _hand_orientation(pose: Pose, side: str) -> np.ndarray | None:
    q = pose.orientation(f"{side}_hand")
    if q is None:
        q = pose.orientation(f"{side}_wrist")
    return None if q is None else _quat_xyzw_matrix(q)


class JointFilter:
    """Exponential smoothing, then a per-joint velocity bound and position limits.

    After ``reset`` the velocity bound ramps from 5 % to 100 % over ``ramp_time``: the first
    frames of a session bring the robot gently from where it stands to the operator's pose.
    """

    START_FRACTION = 0.05

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        max_velocity: np.ndarray,
        smoothing_time: float,
        velocity_smoothing_time: float,
        ramp_time: float = 0.0,
    ):
        self.lower, self.upper, self.max_velocity = lower, upper, max_velocity
        self.tau, self.tau_v, self.ramp_time = smoothing_time, velocity_smoothing_time, ramp_time
        self.q = self.smoothed = self.dq = None
        self.elapsed = 0.0

    def reset(self, q: np.ndarray) -> None:
        self.q = np.array(q, dtype=np.float64)
        self.smoothed = self.q.copy()
        self.dq = np.zeros_like(self.q)
        self.elapsed = 0.0

    def step(self, target: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        if not (0.0 < dt <= 1.0):
            raise InvalidInputError(f"filter dt={dt!r} s is outside (0, 1]")
        a = 1.0 - np.exp(-dt / self.tau) if self.tau > 0 else 1.0
        self.smoothed = self.smoothed + a * (target - self.smoothed)
        self.elapsed += dt
        ramp = 1.0 if self.ramp_time <= 0 else min(1.0, max(self.START_FRACTION, self.elapsed / self.ramp_time))
        bound = self.max_velocity * (ramp * dt)
        q = np.minimum(
            np.maximum(self.q + np.minimum(np.maximum(self.smoothed - self.q, -bound), bound), self.lower), self.upper
        )
        v = (q - self.q) / dt
        b = 1.0 - np.exp(-dt / self.tau_v) if self.tau_v > 0 else 1.0
        self.dq = self.dq + b * (v - self.dq)
        self.q = q
        return q.copy(), self.dq.copy()


class Retargeter:
    """Operator pose -> 15 upper joint angles and velocities. Call ``calibrate`` first.

    ``kinematics`` may be shared (it is only read); building one takes a few seconds.
    """

    def __init__(
        self,
        robot: RobotDescription | None = None,
        config: RetargetConfig | None = None,
        *,
        kinematics: UpperBodyKinematics | None = None,
    ):
        self.config = cfg = config or RetargetConfig()
        self.kin = kin = kinematics or UpperBodyKinematics(robot)
        self.robot = kin.robot
        self.joint_names = kin.joint_names
        # NOTE: a private MjData, so that a shared UpperBodyKinematics is never written to.
        self.model, self.data = kin.model, mujoco.MjData(kin.model)
        m = self.model
        self.lower = kin.lower + cfg.limit_margin
        self.upper = kin.upper - cfg.limit_margin
        self.rest = kin.rest.copy()
        if len(kin.torso_joints) != 1:
            raise ConfigError(
                f"retargeting expects one torso (waist yaw) joint, the robot has "
                f"{[self.joint_names[i] for i in kin.torso_joints]}"
            )
        self.waist = int(kin.torso_joints[0])
        self.torso_body = int(kin.robot_model.torso_body)
        self.arm = [np.array(list(kin.role[s].values())) for s in SIDES]  # chain order, shoulder first
        self.elbow_body = [self._body_id(b) for b in self.robot.elbow_bodies]
        jb = m.jnt_bodyid
        self.wrist_body = [
            int(jb[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, self.joint_names[kin.role[s]["wrist_pitch"]])])
            for s in SIDES
        ]
        self.hand_site = [int(x) for x in kin.hand_sites]

        # Robot geometry at rest, in the torso frame.
        d = self.data
        self._fk(self.rest)
        rt, pt = d.xmat[self.torso_body].reshape(3, 3).copy(), d.xpos[self.torso_body].copy()
        elbow_t = (d.xpos[self.elbow_body] - pt) @ rt
        wrist_t = (d.xpos[self.wrist_body] - pt) @ rt
        self.robot_forearm = np.linalg.norm(wrist_t - elbow_t, axis=1)
        self.shoulder_t, self.robot_upper_arm = np.zeros((2, 3)), np.zeros(2)
        for i in range(2):
            self.shoulder_t[i], self.robot_upper_arm[i] = self._shoulder_centre(i, rt, pt)
        self._fk(self.rest)
        self.reach = self.robot_upper_arm + self.robot_forearm
        self.hand_rest_t = [rt.T @ d.site_xmat[s].reshape(3, 3) for s in self.hand_site]

        vmax = kin.velocity_limits * cfg.velocity_scale
        self.filter = JointFilter(
            self.lower, self.upper, vmax, cfg.smoothing_time, cfg.velocity_smoothing_time, cfg.start_ramp_time
        )
        self.calibration: Calibration | None = None
        self.ik = ArmIK(
            kin,
            wrist_bodies=self.wrist_body,
            elbow_bodies=self.elbow_body,
            elbow_weight=cfg.elbow_weight,
            orientation_weight=cfg.orientation_weight,
            pointing_weight=cfg.pointing_weight,
            posture_weight=cfg.posture_weight,
            wrist_posture_weight=cfg.wrist_posture_weight,
            damping=cfg.damping,
            limit_margin=cfg.limit_margin,
            collision_distance=cfg.collision_distance,
            collision_detection_distance=cfg.collision_detection_distance,
        )
        self.reset()

    def _body_id(self, name: str) -> int:
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i < 0:
            raise UnknownNameError("body", name, [self.model.body(k).name for k in range(self.model.nbody)])
        return i

    def _shoulder_centre(
        self, side: int, rt: np.ndarray, pt: np.ndarray, samples: int = 300
    ) -> tuple[np.ndarray, float]:
        """Functional shoulder centre (torso frame) and upper-arm length: a sphere fitted to the elbow.

        NOTE: the G1's three shoulder axes do not meet (offsets of several cm), so no body origin
        keeps a constant distance to the elbow; the centre of the sphere that the elbow sweeps
        (least squares over shoulder angles inside the limits) varies ~5x less than the
        shoulder-pitch origin does.
        """
        idx = self.arm[side][:3]
        rng = np.random.default_rng(0)
        q = np.tile(self.rest, (samples, 1))
        q[:, idx] = rng.uniform(self.lower[idx], self.upper[idx], (samples, len(idx)))
        pts = np.empty((samples, 3))
        for k in range(samples):
            self._fk(q[k])
            pts[k] = rt.T @ (self.data.xpos[self.elbow_body[side]] - pt)
        a = np.c_[2.0 * pts, np.ones(samples)]
        x, *_ = np.linalg.lstsq(a, (pts**2).sum(axis=1), rcond=None)
        centre = x[:3]
        return centre, float(np.linalg.norm(pts - centre, axis=1).mean())

    # ------------------------------------------------------------ state
    def reset(self, q: np.ndarray | None = None) -> None:
        """Start from ``q`` (default: the rest pose, where the robot stands)."""
        q0 = self.rest if q is None else np.asarray(q, dtype=np.float64)
        self.q_ik = np.minimum(np.maximum(q0, self.lower), self.upper)
        self.filter.reset(self.q_ik)

    @property
    def calibrated(self) -> bool:
        return self.calibration is not None

    def calibrate(self, poses: Pose | Sequence[Pose]) -> Calibration:
        """Calibrate from one or more neutral-pose frames (median segment lengths).

        Raises InvalidInputError naming the segment when an operator length is implausible, and
        naming the side when the poses are not the neutral pose (an arm not hanging, or moving).
        """
        poses = [poses] if isinstance(poses, Pose) else list(poses)
        if not poses:
            raise InvalidInputError("calibration needs at least one pose")
        upper, fore, offsets = np.zeros(2), np.zeros(2), []
        for i, side in enumerate(SIDES):
            s = np.array([p.position(f"{side}_shoulder") for p in poses])
            e = np.array([p.position(f"{side}_elbow") for p in poses])
            w = np.array([p.position(f"{side}_wrist") for p in poses])
            upper[i] = float(np.median(np.linalg.norm(e - s, axis=1)))
            fore[i] = float(np.median(np.linalg.norm(w - e, axis=1)))
            for name, v in (
                (f"{side} upper arm (shoulder-elbow)", upper[i]),
                (f"{side} forearm (elbow-wrist)", fore[i]),
            ):
                if not (SEGMENT_RANGE[0] <= v <= SEGMENT_RANGE[1]):
                    raise InvalidInputError(
                        f"calibration: operator {name} is {v:.3f} m, outside {SEGMENT_RANGE} m; "
                        "are the keypoints in metres and the operator in view?"
                    )
            _check_neutral(side, s, e, w)
            r_hand = _hand_orientation(poses[0], side)
            if r_hand is None:
                offsets.append(None)
            else:
                r_local = rot_z(torso_yaw(poses[0])).T @ r_hand
                offsets.append(r_local.T @ self.hand_rest_t[i])
        self.calibration = Calibration(
            self.robot_upper_arm / upper, self.robot_forearm / fore, upper, fore, tuple(offsets)
        )
        return self.calibration

    # ------------------------------------------------------------ mapping
    def targets(self, pose: Pose) -> ArmTargets:
        """Operator pose -> robot targets in the robot's torso frame (needs a calibration)."""
        cal = self.calibration
        if cal is None:
            raise InvalidInputError("retargeter is not calibrated: call calibrate() with a neutral pose first")
        yaw = torso_yaw(pose)
        waist = min(
            max(self.rest[self.waist] + self.config.waist_gain * yaw, self.lower[self.waist]), self.upper[self.waist]
        )
        r_op = rot_z(yaw)
        elbows, wrists, rots, dirs = np.zeros((2, 3)), np.zeros((2, 3)), [], []
        for i, side in enumerate(SIDES):
            s, e, w = (pose.position(f"{side}_{k}") for k in ("shoulder", "elbow", "wrist"))
            elbow = self.shoulder_t[i] + cal.upper_arm_scale[i] * (r_op.T @ (e - s))
            wrist = elbow + cal.forearm_scale[i] * (r_op.T @ (w - e))
            reach = wrist - self.shoulder_t[i]
            n, lim = np.linalg.norm(reach), 0.995 * self.reach[i]
            if n > lim:
                wrist = self.shoulder_t[i] + reach * (lim / n)
            elbows[i], wrists[i] = elbow, wrist
            r_hand = _hand_orientation(pose, side) if cal.hand_offsets[i] is not None else None
            rots.append(None if r_hand is None else r_op.T @ r_hand @ cal.hand_offsets[i])
            direction = None
            if r_hand is None and pose.has(f"{side}_hand"):
                v = r_op.T @ (pose.position(f"{side}_hand") - w)
                nv = np.linalg.norm(v)
                direction = v / nv if nv > 1e-3 else None
            dirs.append(direction)
        return ArmTargets(waist, elbows, wrists, tuple(rots), tuple(dirs))

    # ------------------------------------------------------------ IK
    def _fk(self, q: np.ndarray) -> None:
        d = self.data
        d.qpos[:] = self.kin.qpos0
        d.qpos[self.kin.qpos_adr] = q
        mujoco.mj_kinematics(self.model, d)

    def solve(
        self, targets: ArmTargets, q_init: np.ndarray | None = None, iterations: int | None = None, dt: float = 0.01
    ) -> IKSolution:
        """IK for ``targets`` from ``q_init`` (default: the previous solution); no joint moves
        faster than its velocity limit over ``dt`` (s, the frame period)."""
        q = np.array(self.q_ik if q_init is None else q_init, dtype=np.float64)
        q[self.waist] = targets.waist
        q = np.minimum(np.maximum(q, self.lower), self.upper)
        res = self.ik.solve(
            q,
            targets.elbow,
            targets.wrist,
            targets.hand_rotation,
            targets.hand_direction,
            iterations=self.config.iterations if iterations is None else iterations,
            step_tolerance=self.config.step_tolerance,
            dt=dt,
        )
        return IKSolution(q=res.q, wrist_error=res.wrist_error, hand_error=res.hand_error, iterations=res.iterations)

    # ------------------------------------------------------------ per frame
    def step(self, pose: Pose, dt: float) -> RetargetResult:
        """Retarget one frame ``dt`` s after the previous one: IK, then the filter."""
        sol = self.solve(self.targets(pose), dt=dt)
        self.q_ik = sol.q
        q, dq = self.filter.step(sol.q, dt)
        return RetargetResult(q=q, dq=dq, ik=sol)

    # ------------------------------------------------------------ kinematics for callers and tests
    def points(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World positions (2, 3) of the robot's functional shoulder centres, elbow and wrist
        points and hand sites at ``q``, hand and torso rotations."""
        self._fk(np.asarray(q, dtype=np.float64))
        d = self.data
        rt, pt = d.xmat[self.torso_body].reshape(3, 3), d.xpos[self.torso_body]
        return {
            "shoulder": pt + self.shoulder_t @ rt.T,
            "elbow": d.xpos[self.elbow_body].copy(),
            "wrist": d.xpos[self.wrist_body].copy(),
            "hand": d.site_xpos[self.hand_site].copy(),
            "hand_rotation": d.site_xmat[self.hand_site].reshape(2, 3, 3).copy(),
            "torso": d.xpos[self.torso_body].copy(),
            "torso_rotation": d.xmat[self.torso_body].reshape(3, 3).copy(),
        }
