"""The retargeting's two-arm inverse kinematics, on mink with the daqp QP solver (no rclpy).

Each iteration is one mink differential-IK step (a QP over both arms' 14 joints):

- tasks: wrist and elbow positions (``FrameTask``, position only), the hand site's orientation
  (``FrameTask``, orientation only) or its pointing direction (``PointingTask``, below), and a
  posture task pulling every joint to its rest angle;
- limits: joint positions inside the robot's limits shrunk by a margin (``ConfigurationLimit``),
  joint speeds inside the robot's velocity limits over the frame (``VelocityLimit``), and a
  minimum distance between each arm's collision geoms and the torso's
  (``CollisionAvoidanceLimit``).

The model is the robot's, reduced to the two arms below a fixed torso: every other joint is
deleted, so the QP has the arm joints only and targets are given in the torso frame. The waist
yaw never enters (the retargeter sets it directly). Units: m, rad, s.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from top_core.errors import InvalidInputError
from top_core.model import build_spec
from top_motion.kinematics import SIDES, UpperBodyKinematics

QP_SOLVER = "daqp"


def torso_frame_arm_model(kin: UpperBodyKinematics) -> mujoco.MjModel:
    """The robot's model with only the arm joints of ``kin`` (legs, waist and base welded).

    Joint ranges are the robot description's, so that mink's limits are the description's.
    """
    spec = build_spec(kin.robot, fixed_base=True)
    for act in list(spec.actuators):
        spec.delete(act)
    arm = {kin.joint_names[i]: i for s in SIDES for i in kin.arm[s]}
    for joint in list(spec.joints):
        if joint.name not in arm:
            spec.delete(joint)
    for joint in spec.joints:
        i = arm[joint.name]
        joint.range = np.array([kin.lower[i], kin.upper[i]])
    return spec.compile()


class PointingTask(mink.Task):
    r"""Point the segment from a body's origin to a site along a target direction.

    With :math:`r = p_{site} - p_{body}` and :math:`a = r / |r|` (world frame), the error is
    :math:`e = a - d` for the unit target :math:`d`, and its Jacobian
    :math:`(I - a a^T) (J_{site} - J_{body}) / |r|` (positional Jacobians, world frame).
    Unlike ``mink.AxisAlignTask`` the direction is not fixed in one frame: the segment spans
    the wrist joints, so its direction in the hand frame changes with them.
    """

    k = 3

    def __init__(self, model: mujoco.MjModel, body: int, site: int, cost: float):
        if not (0 <= body < model.nbody and 0 <= site < model.nsite):
            raise InvalidInputError(
                f"pointing segment body {body} / site {site}: the model has "
                f"{model.nbody} bodies and {model.nsite} sites"
            )
        super().__init__(cost=np.full(self.k, cost))
        self.body, self.site = body, site
        self.target: np.ndarray | None = None
        self._jac_body, self._jac_site = np.zeros((3, model.nv)), np.zeros((3, model.nv))

    def set_target(self, direction: np.ndarray) -> None:
        """``direction``: (3,) world frame, non-zero (normalised here)."""
        n = float(np.linalg.norm(direction))
        if not (n > 1e-9):
            raise InvalidInputError(f"pointing direction {direction!r} has no length")
        self.target = np.asarray(direction, dtype=np.float64) / n

    def _error_and_jacobian(self, configuration: mink.Configuration) -> tuple[np.ndarray, np.ndarray]:
        if self.target is None:
            raise mink.TargetNotSet(self.__class__.__name__)
        m, d = configuration.model, configuration.data
        r = d.site_xpos[self.site] - d.xpos[self.body]
        n = float(np.linalg.norm(r))
        a = r / n
        mujoco.mj_jacBody(m, d, self._jac_body, None, self.body)
        mujoco.mj_jacSite(m, d, self._jac_site, None, self.site)
        jr = (self._jac_site - self._jac_body) / n
        return a - self.target, jr - np.outer(a, a @ jr)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return self._error_and_jacobian(configuration)[0]

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self._error_and_jacobian(configuration)[1]

    def compute_qp_residual(self, configuration: mink.Configuration) -> tuple[np.ndarray, np.ndarray, float]:
        return self._weighted_residual(*self._error_and_jacobian(configuration))


@dataclass(frozen=True)
class ArmIKResult:
    q: np.ndarray  # (15,) rad, upper-joint order (the waist as given)
    wrist_error: float  # m, largest wrist position error of the two arms
    hand_error: float  # rad (orientation) or unit-vector error (pointing), largest; 0 without hand goals
    iterations: int


class ArmIK:
    """Both arms' IK, warm-started from the caller's angles; see the module docstring.

    ``wrist_bodies``, ``elbow_bodies``: (left, right) ids in ``kin.model`` of the bodies whose
    origins are the wrist and elbow points.
    Weights are relative to the wrist position task's 1 (per m of error): ``elbow_weight`` per
    m, ``orientation_weight`` per rad, ``pointing_weight`` per unit of direction error,
    ``posture_weight`` per rad (``wrist_posture_weight`` on the wrist joints of an arm without
    a hand goal). ``damping`` (m) regularises every step; ``limit_margin`` (rad) shrinks the
    joint limits; the arms keep ``collision_distance`` (m) from the torso, the limit acting on
    geom pairs closer than ``collision_detection_distance``.
    """

    def __init__(
        self,
        kin: UpperBodyKinematics,
        *,
        wrist_bodies: list[int],
        elbow_bodies: list[int],
        elbow_weight: float,
        orientation_weight: float,
        pointing_weight: float,
        posture_weight: float,
        wrist_posture_weight: float,
        damping: float,
        limit_margin: float,
        collision_distance: float,
        collision_detection_distance: float,
        collision_gain: float = 0.85,
    ):
        if not (0.0 <= collision_distance < collision_detection_distance):
            raise InvalidInputError(
                f"collision_distance={collision_distance} m must lie in [0, "
                f"collision_detection_distance={collision_detection_distance} m)"
            )
        self.kin = kin
        self.model = model = torso_frame_arm_model(kin)
        self.configuration = mink.Configuration(model)
        km = kin.model

        def same(obj: mujoco.mjtObj, kid: int) -> int:
            return mujoco.mj_name2id(model, obj, mujoco.mj_id2name(km, obj, kid))

        body, site = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_SITE
        arm_all = np.concatenate([kin.arm[s] for s in SIDES])  # indices into the 15 upper joints
        jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, kin.joint_names[i]) for i in arm_all]
        self._upper = arm_all  # upper index of each ...
        self._qadr = model.jnt_qposadr[jid]  # ... qpos address
        self._vadr = model.jnt_dofadr[jid]
        self.wrist_body = [same(body, b) for b in wrist_bodies]
        self.elbow_body = [same(body, b) for b in elbow_bodies]
        self.hand_site = [same(site, int(s)) for s in kin.hand_sites]
        torso = same(body, int(kin.robot_model.torso_body))
        d = self.configuration.data
        self._torso_pos, self._torso_rot = d.xpos[torso].copy(), d.xmat[torso].reshape(3, 3).copy()

        self.wrist_tasks = [mink.FrameTask(b, "body", position_cost=1.0, orientation_cost=0.0) for b in self.wrist_body]
        self.elbow_tasks = [
            mink.FrameTask(b, "body", position_cost=elbow_weight, orientation_cost=0.0) for b in self.elbow_body
        ]
        self.hand_tasks = [
            mink.FrameTask(s, "site", position_cost=0.0, orientation_cost=orientation_weight) for s in self.hand_site
        ]
        self.pointing_tasks = [
            PointingTask(model, w, s, pointing_weight) for w, s in zip(self.wrist_body, self.hand_site, strict=True)
        ]
        self.posture_task = mink.PostureTask(model, cost=posture_weight)
        rest = np.zeros(model.nq)
        rest[self._qadr] = kin.rest[arm_all]
        self.posture_task.set_target(rest)
        self._posture_cost = np.full(model.nv, posture_weight)
        self._wrist_dofs = [self._vadr[np.isin(arm_all, kin.wrist[s])] for s in SIDES]
        self.elbow_weight, self.orientation_weight = elbow_weight, orientation_weight
        self.pointing_weight, self.wrist_posture_weight = pointing_weight, wrist_posture_weight
        self.damping = damping

        self.lower = kin.lower + limit_margin
        self.upper = kin.upper - limit_margin
        # NOTE: mink leaves out parent-child pairs (the torso and the shoulder pitch link). The
        # shoulder roll link, one joint further, sits in the torso's shoulder recess: against
        # the torso mesh's convex hull (what MuJoCo measures a mesh by) it reads as touching or
        # overlapping over most of the shoulder's range, so it is left out too.
        parent = model.body_parentid
        torso_geoms = self._collision_geoms(lambda b: b == torso)
        self.collision_pairs = [
            (self._collision_geoms(lambda b, s=s: self._below(b, s) and parent[parent[b]] != torso), torso_geoms)
            for s in self._shoulders()
        ]
        self.collision_gain = collision_gain
        self._collision = mink.CollisionAvoidanceLimit(
            model,
            self.collision_pairs,
            gain=collision_gain,
            minimum_distance_from_collisions=collision_distance,
            collision_detection_distance=collision_detection_distance,
        )
        self.limits: list[mink.Limit] = [
            mink.ConfigurationLimit(model, gain=1.0, min_distance_from_limits=limit_margin),
            mink.VelocityLimit(model, {kin.joint_names[i]: kin.velocity_limits[i] for i in arm_all}),
            self._collision,
        ]

    # ------------------------------------------------------------ model helpers
    def _shoulders(self) -> list[int]:
        return [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, b) for b in self.kin.robot.shoulder_bodies]

    def _below(self, b: int, ancestor: int) -> bool:
        while b != 0:
            if b == ancestor:
                return True
            b = int(self.model.body_parentid[b])
        return False

    def _collision_geoms(self, on_body) -> list[int]:
        m = self.model
        return [
            g for g in range(m.ngeom) if on_body(int(m.geom_bodyid[g])) and (m.geom_contype[g] | m.geom_conaffinity[g])
        ]

    def to_world(self, p: np.ndarray) -> np.ndarray:
        """Torso-frame point(s) (..., 3) -> this model's world frame."""
        return self._torso_pos + p @ self._torso_rot.T

    def set_q(self, q: np.ndarray) -> None:
        """Put the arm angles of upper pose ``q`` (15,) into the configuration."""
        qpos = self.configuration.data.qpos.copy()
        qpos[self._qadr] = q[self._upper]
        self.configuration.update(qpos)

    # ------------------------------------------------------------ solve
    def solve(
        self,
        q: np.ndarray,
        elbow: np.ndarray,
        wrist: np.ndarray,
        hand_rotation: tuple,
        hand_direction: tuple,
        *,
        iterations: int,
        step_tolerance: float,
        dt: float,
    ) -> ArmIKResult:
        """IK from upper pose ``q`` (15,) to torso-frame targets: ``elbow``, ``wrist`` (2, 3) m,
        per side a (3, 3) hand rotation or None and a (3,) unit hand direction or None (the
        rotation wins). At most ``iterations`` QP steps, fewer once the largest joint step is
        below ``step_tolerance`` (rad); together they move no joint faster than its velocity
        limit over ``dt`` (s). ``q`` must lie inside the shrunk limits."""
        if not (0.0 < dt <= 1.0):
            raise InvalidInputError(f"IK dt={dt!r} s is outside (0, 1]")
        if not (iterations >= 1):
            raise InvalidInputError(f"IK iterations={iterations!r}: at least 1")
        conf = self.configuration
        self.set_q(q)
        rot = self._torso_rot
        goal_w, goal_e = self.to_world(wrist), self.to_world(elbow)
        tasks: list[mink.Task] = [*self.wrist_tasks]
        if self.elbow_weight > 0:
            tasks += self.elbow_tasks
        cost = self._posture_cost.copy()
        hand_tasks: list[mink.Task] = []  # the hand goals, weighted or not (their errors are reported)
        for i in range(2):
            if hand_rotation[i] is not None:
                r = rot @ hand_rotation[i]
                self.hand_tasks[i].set_target(mink.SE3.from_rotation(mink.SO3.from_matrix(r)))
                hand_tasks.append(self.hand_tasks[i])
                if self.orientation_weight > 0:
                    tasks.append(self.hand_tasks[i])
            elif hand_direction[i] is not None:
                self.pointing_tasks[i].set_target(rot @ hand_direction[i])
                hand_tasks.append(self.pointing_tasks[i])
                if self.pointing_weight > 0:
                    tasks.append(self.pointing_tasks[i])
            else:
                cost[self._wrist_dofs[i]] = self.wrist_posture_weight
        self.posture_task.set_cost(cost)
        tasks.append(self.posture_task)
        # NOTE: the iterations share the frame's dt, so that together they respect the
        # velocity limit. mink divides the collision bound by dt although the QP variable is a
        # displacement: the gain is scaled by the same dt, so that one step closes at most
        # gain x (distance - minimum) m of the gap.
        h = dt / iterations
        self._collision.gain = self.collision_gain * h
        lam = self.damping**2
        d = conf.data
        it = 0
        while it < iterations:
            # NOTE: a position-only FrameTask's error is the translation of an SE(3) log: with
            # the target's rotation equal to the frame's own, it is exactly the position error
            # (in the frame's axes).
            for i in range(2):
                b = self.wrist_body[i]
                self.wrist_tasks[i].set_target(mink.SE3(wxyz_xyz=np.concatenate((d.xquat[b], goal_w[i]))))
                if self.elbow_weight > 0:
                    b = self.elbow_body[i]
                    self.elbow_tasks[i].set_target(mink.SE3(wxyz_xyz=np.concatenate((d.xquat[b], goal_e[i]))))
            try:
                v = mink.solve_ik(conf, tasks, h, QP_SOLVER, damping=lam, limits=self.limits)
            except mink.NoSolutionFound as e:
                raise InvalidInputError(f"IK: {e} (iteration {it + 1} of {iterations})") from e
            it += 1
            conf.integrate_inplace(v, h)
            if float(np.abs(v).max()) * h < step_tolerance:
                break
        out = np.array(q, dtype=np.float64)
        out[self._upper] = np.minimum(np.maximum(d.qpos[self._qadr], self.lower[self._upper]), self.upper[self._upper])
        wrist_err = float(np.linalg.norm(d.xpos[self.wrist_body] - goal_w, axis=1).max())
        hand_err = 0.0
        for task in hand_tasks:
            err = task.compute_error(conf)
            hand_err = max(hand_err, float(np.linalg.norm(err[3:] if isinstance(task, mink.FrameTask) else err)))
        return ArmIKResult(q=out, wrist_error=wrist_err, hand_error=hand_err, iterations=it)
