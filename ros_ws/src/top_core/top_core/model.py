"""Build the simulated robot from its description with ``mujoco.MjSpec``.

Changes to the Menagerie model are made here, in code (the model is never copied):
- locked joints are deleted, welding their child bodies at the zero angle;
- the kp=500 position servos are replaced by torque motors clamped to each joint's
  torque limit (our PD law computes the torque);
- hand sites are added at the palm centres;
- keyframes are dropped (their qpos no longer fits);
- optional payload mass at the hands.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from top_core.errors import UnknownNameError
from top_core.robots.description import RobotDescription

FLOOR_GEOM = "floor"
HAND_SITES = ("left_hand", "right_hand")


def build_spec(
    robot: RobotDescription,
    *,
    timestep: float = 0.002,
    payload_kg: float = 0.0,
    actuation: str = "torque",
    fixed_base: bool = False,
    leg_gains: str = "policy",
) -> mujoco.MjSpec:
    """``actuation``: "torque" (motors, torque from our PD law) or "servo" (MuJoCo evaluates the
    same PD law with the robot's default gains, or with the hold gains on the legs when
    ``leg_gains`` is "hold", see :func:`top_core.pd.servo_ctrl`).
    ``fixed_base``: pin the base in the air at the standing height (the "Fixed Root" reference
    execution of the evaluation: the upper body tracks with nothing to balance)."""
    if actuation not in ("torque", "servo"):
        raise ValueError(f"actuation {actuation!r} is not one of ['torque', 'servo']")
    spec = mujoco.MjSpec.from_file(robot.model_path())
    spec.option.timestep = timestep
    for key in list(spec.keys):
        spec.delete(key)
    for act in list(spec.actuators):
        spec.delete(act)
    joint_names = {j.name for j in spec.joints}
    for name in robot.locked_joints:
        if name not in joint_names:
            raise UnknownNameError("locked joint", name, sorted(joint_names))
        spec.delete(spec.joint(name))
    if fixed_base:
        base = spec.body(robot.base_body)
        for j in list(base.joints):
            spec.delete(j)
        base.pos = np.array([0.0, 0.0, robot.default_base_height + 0.05])
    kp_all, kd_all = robot.gains(leg_gains)
    for k, js in enumerate(robot.joints):
        if spec.joint(js.name) is None:
            raise UnknownNameError("joint", js.name, sorted(joint_names))
        act = spec.add_actuator()
        act.name = js.name
        act.target = js.name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        if actuation == "torque":
            act.set_to_motor()
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = np.array([-js.torque_limit, js.torque_limit])
        else:
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            act.gainprm[0] = kp_all[k]
            act.biasprm[:3] = (0.0, -kp_all[k], -kd_all[k])
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = np.array([-js.torque_limit, js.torque_limit])
    for side, body_name in zip(HAND_SITES, robot.hand_bodies, strict=True):
        body = spec.body(body_name)
        if body is None:
            raise UnknownNameError("body", body_name, [b.name for b in spec.bodies])
        site = body.add_site()
        site.name = side
        site.pos = np.array(robot.hand_site_offset)
        if payload_kg > 0.0:
            # A point mass at the palm: grows mass and inertia consistently.
            load = body.add_body()
            load.name = f"{side}_payload"
            load.pos = np.array(robot.hand_site_offset)
            load.mass = payload_kg / 1.0
            load.inertia = np.full(3, 1e-5)
            # the inertial frame at the body's origin (the palm): left unset, the compiler puts it
            # at the body's pos once more, 0.1 m beyond the palm
            load.ipos = np.zeros(3)
            load.iquat = np.array([1.0, 0.0, 0.0, 0.0])
            load.explicitinertial = True
    return spec


@dataclass
class RobotModel:
    """A compiled model plus the index maps from control order into MuJoCo arrays."""

    robot: RobotDescription
    model: mujoco.MjModel
    qpos_idx: np.ndarray  # (n,) qpos address of each controlled joint
    dof_idx: np.ndarray  # (n,) dof address of each controlled joint
    base_body: int
    torso_body: int
    foot_bodies: np.ndarray  # (2,)
    hand_sites: np.ndarray  # (2,)
    floor_geom: int
    foot_geoms: frozenset[int]
    imu_gyro_adr: int
    imu_acc_adr: int
    free_base: bool

    @classmethod
    def build(
        cls,
        robot: RobotDescription,
        *,
        timestep: float = 0.002,
        payload_kg: float = 0.0,
        actuation: str = "torque",
        fixed_base: bool = False,
    ) -> RobotModel:
        model = build_spec(
            robot, timestep=timestep, payload_kg=payload_kg, actuation=actuation, fixed_base=fixed_base
        ).compile()
        return cls.from_model(robot, model)

    @classmethod
    def from_model(cls, robot: RobotDescription, model: mujoco.MjModel) -> RobotModel:
        def jid(name: str) -> int:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if i < 0:
                raise UnknownNameError("joint", name, [model.joint(k).name for k in range(model.njnt)])
            return i

        def bid(name: str) -> int:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            if i < 0:
                raise UnknownNameError("body", name, [model.body(k).name for k in range(model.nbody)])
            return i

        jids = [jid(n) for n in robot.joint_names]
        for k, n in enumerate(robot.joint_names):
            a = model.actuator(k)
            if a.name != n:
                raise UnknownNameError("actuator (in control order)", a.name, robot.joint_names)
        feet = np.array([bid(n) for n in robot.foot_bodies])
        foot_geoms = frozenset(
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] in feet and model.geom_contype[g] | model.geom_conaffinity[g]
        )
        sensor = {model.sensor(i).name: i for i in range(model.nsensor)}
        gyro = f"imu-{robot.base_body}-angular-velocity"
        acc = f"imu-{robot.base_body}-linear-acceleration"
        return cls(
            robot=robot,
            model=model,
            qpos_idx=np.array([model.jnt_qposadr[j] for j in jids]),
            dof_idx=np.array([model.jnt_dofadr[j] for j in jids]),
            base_body=bid(robot.base_body),
            torso_body=bid(robot.torso_body),
            foot_bodies=feet,
            hand_sites=np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in HAND_SITES]),
            floor_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM),
            foot_geoms=foot_geoms,
            imu_gyro_adr=int(model.sensor_adr[sensor[gyro]]) if gyro in sensor else -1,
            imu_acc_adr=int(model.sensor_adr[sensor[acc]]) if acc in sensor else -1,
            free_base=bool(model.njnt and model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE),
        )

    def default_qpos(self) -> np.ndarray:
        """Standing pose: default joints, base upright, lowest foot point touching the floor."""
        data = mujoco.MjData(self.model)
        qpos = self.model.qpos0.copy()
        qpos[self.qpos_idx] = self.robot.default_positions
        if not self.free_base:
            return qpos
        qpos[0:3] = (0.0, 0.0, 1.0)
        qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, data)
        qpos[2] = 1.0 - self.lowest_foot_point(data)
        return qpos

    def lowest_foot_point(self, data: mujoco.MjData) -> float:
        """World height (m) of the feet's lowest point in ``data``'s current kinematics (the feet's
        contact geoms are spheres in the Menagerie G1: ``geom_size[0]`` is their radius)."""
        return float(min(data.geom_xpos[g][2] - self.model.geom_size[g][0] for g in self.foot_geoms))
