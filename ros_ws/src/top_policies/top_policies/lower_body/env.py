"""Vectorised training environment of the lower-body balance policy (pure Python + MuJoCo, no ROS).

Shares with the node graph: the robot module, the PD law (evaluated by MuJoCo servos with
:func:`top_core.pd.servo_ctrl`, exactly the sim bridge's law), the observation builder and the
action mapping. Steps all robots in C threads with ``mujoco.rollout``.

Each episode: a random clip of the training set, a random fixed dt in ``dt_range`` (so the
policy sees the speeds TOP will produce), the clip's amplitude factor alpha from the curriculum,
and freshly sampled domain randomisation.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from top_core.model import RobotModel, build_spec
from top_core.pd import pd_torque, servo_ctrl
from top_core.retiming import FRAME_PERIOD
from top_core.robots import get_robot
from top_core.rotations import IDENTITY_6D
from top_policies.lower_body import rewards as R
from top_policies.lower_body.config import LowerBodyEnvConfig
from top_policies.lower_body.observation import ObservationBuilder, leg_targets, projected_gravity_batch


@dataclass
class MotionLibrary:
    """Training clips flattened into one array, with optional per-frame latents."""

    positions: np.ndarray  # (F, 15)
    velocities: np.ndarray  # (F, 15)
    latents: np.ndarray  # (F, D) (D = 0 without a prior)
    offsets: np.ndarray  # (C,) first frame of each clip
    lengths: np.ndarray  # (C,)
    names: list[str]

    @classmethod
    def from_clips(cls, clips, latents: list[np.ndarray] | None = None) -> MotionLibrary:
        pos = [np.asarray(c.positions) for c in clips]
        vel = [np.asarray(c.velocities) for c in clips]
        lengths = np.array([len(p) for p in pos])
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        lat = np.concatenate(latents) if latents is not None else np.zeros((lengths.sum(), 0))
        return cls(
            np.concatenate(pos),
            np.concatenate(vel),
            lat.astype(np.float32),
            offsets,
            lengths,
            [c.source_id for c in clips],
        )

    @property
    def num_clips(self) -> int:
        return len(self.lengths)


def _env_model(robot, cfg: LowerBodyEnvConfig) -> tuple[RobotModel, dict]:
    spec = build_spec(robot, timestep=cfg.physics_dt, actuation="servo", leg_gains=cfg.leg_gains)
    for site in ("left_foot", "right_foot"):
        for kind in ("framepos", "framelinvel"):
            s = spec.add_sensor()
            s.name = f"{site}_{kind}"
            s.type = mujoco.mjtSensor.mjSENS_FRAMEPOS if kind == "framepos" else mujoco.mjtSensor.mjSENS_FRAMELINVEL
            s.objtype = mujoco.mjtObj.mjOBJ_SITE
            s.objname = site
    # whole-body CoM (TOP's support-constraint reward): the subtree of the root body
    s = spec.add_sensor()
    s.name = "com"
    s.type = mujoco.mjtSensor.mjSENS_SUBTREECOM
    s.objtype = mujoco.mjtObj.mjOBJ_BODY
    s.objname = robot.base_body
    for name in robot.leg_joint_names:
        s = spec.add_sensor()
        s.name = f"{name}_force"
        s.type = mujoco.mjtSensor.mjSENS_ACTUATORFRC
        s.objtype = mujoco.mjtObj.mjOBJ_ACTUATOR
        s.objname = name
    rm = RobotModel.from_model(robot, spec.compile())
    m = rm.model
    adr = {m.sensor(i).name: (int(m.sensor_adr[i]), int(m.sensor_dim[i])) for i in range(m.nsensor)}
    return rm, adr


class LowerBodyEnv:
    def __init__(self, cfg: LowerBodyEnvConfig, motions: MotionLibrary):
        self.cfg = cfg
        self.robot = robot = get_robot(cfg.robot)
        self.motions = motions
        self.rng = np.random.default_rng(cfg.seed)
        self.robot_model, self._sensor = _env_model(robot, cfg)
        self._kp, self._kd = robot.gains(cfg.leg_gains)
        m = self.model = self.robot_model.model
        n = self.num_envs = cfg.num_envs
        self.substeps = int(round(cfg.control_period / cfg.physics_dt))
        self.max_ticks = cfg.episode_ticks
        self._nominal = {
            k: getattr(m, k).copy()
            for k in (
                "geom_friction",
                "body_mass",
                "body_inertia",
                "body_ipos",
                "actuator_gainprm",
                "actuator_biasprm",
                "actuator_forcerange",
                "dof_damping",
            )
        }
        self.models = [copy.deepcopy(m) for _ in range(n)] if cfg.randomization.enabled else [m] * n
        self.datas = [mujoco.MjData(m) for _ in range(max(1, cfg.threads))]
        self._scratch = mujoco.MjData(m)
        self._spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.nstate = mujoco.mj_stateSize(m, self._spec)
        self._qpos0 = 1  # state layout: time, qpos, qvel, ...
        self._qvel0 = 1 + m.nq
        self._ctrl_spec = int(mujoco.mjtState.mjSTATE_CTRL) | int(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        self.state = np.zeros((n, self.nstate))
        self.latent_dim = motions.latents.shape[1] if cfg.use_latent else 0
        if cfg.use_latent and self.latent_dim == 0:
            raise ValueError("use_latent=True needs a motion library with latents (encode the clips with the VAE)")
        self.obs_builder = ObservationBuilder(robot, batch=n, history=cfg.history, latent_dim=self.latent_dim)
        self.num_obs = self.obs_builder.layout.dim
        self.num_critic_obs = self.num_obs + 6
        self.num_actions = 12
        up, leg = robot.upper_indices, robot.leg_indices
        self._up, self._leg = up, leg
        self._qidx = self.robot_model.qpos_idx
        self._didx = self.robot_model.dof_idx
        # per-env episode state
        self.clip = np.zeros(n, dtype=np.int64)
        self.playhead = np.zeros(n)
        self.ticks_past_end = np.zeros(n, dtype=np.int64)
        self.dt = np.full(n, 0.01)
        self.ticks = np.zeros(n, dtype=np.int64)
        self.action = np.zeros((n, 12))
        self.last_action = np.zeros((n, 12))
        self.prev_action = np.zeros((n, 12))  # a_{t-2}
        self.prev_lin_vel = np.zeros((n, 3))
        self.prev_leg_target = np.tile(robot.default_positions[leg], (n, 1))
        self.delay_steps = np.zeros(n, dtype=np.int64)
        self.feet_z0 = np.zeros((n, 2))
        self.prev_dq = np.zeros((n, 27))
        self.next_push = np.zeros(n)
        self.next_disturb = np.zeros(n)
        self.disturb_until = np.zeros(n)
        self.disturb = np.zeros((n, 3))
        self.strength = np.ones(n)
        self.alpha = np.full(motions.num_clips, cfg.curriculum.initial if cfg.curriculum.enabled else 1.0)
        rc = cfg.randomization_curriculum
        self._dr_falls = self._dr_ended = 0  # episodes ended (and fallen) since the last decision
        self.set_randomization_level(rc.initial if rc.enabled else 1.0)
        self.episode_sums: dict[str, np.ndarray] = {}
        self._sensordata = None
        self._leans = None
        if cfg.stance_lean:
            from top_core.centroidal import CentroidalModel
            from top_core.lean import StanceLean

            shared = CentroidalModel(robot)
            self._leans = [StanceLean(robot, cfg.control_period, model=shared) for _ in range(n)]
            # the upper body's last command (the legs' is prev_leg_target): the torque the motors
            # apply now (what a robot's torque estimate reports) is the PD law on it and the state
            self._up_des_prev = np.tile(robot.default_positions[self._up], (n, 1))
            self._dup_des_prev = np.zeros((n, len(self._up)))
            self._torque_limit = robot.torque_limits
        self.reset(np.arange(n))

    # ------------------------------------------------------------------ reference
    def _reference(self):
        """Interpolated upper-body target at the playhead (vectorised Playhead, same semantics)."""
        mo = self.motions
        L = mo.lengths[self.clip]
        x = self.playhead / FRAME_PERIOD
        i = np.minimum(np.floor(x + 1e-9).astype(np.int64), L - 1)
        j = np.minimum(i + 1, L - 1)
        a = np.where(j > i, np.clip(x - i, 0.0, 1.0), 0.0)[:, None]
        base = mo.offsets[self.clip]
        pos = (1 - a) * mo.positions[base + i] + a * mo.positions[base + j]
        vel = ((1 - a) * mo.velocities[base + i] + a * mo.velocities[base + j]) * (FRAME_PERIOD / self.dt)[:, None]
        vel[self._at_clip_end()] = 0.0
        nearest = np.where(a[:, 0] < 0.5, i, j)
        z = mo.latents[base + nearest] if self.latent_dim else None
        alpha = self.alpha[self.clip][:, None]
        q0 = self.robot.default_positions[self._up]
        return q0 + alpha * (pos - q0), alpha * vel, z

    def _at_clip_end(self) -> np.ndarray:
        """(num_envs,) whether the playhead has reached its clip's last frame."""
        return self.playhead >= (self.motions.lengths[self.clip] - 1) * FRAME_PERIOD - 1e-12

    # ------------------------------------------------------------------ reset
    def reset(self, ids: np.ndarray) -> None:
        ids = np.asarray(ids, dtype=np.int64)
        if ids.size == 0:
            return
        cfg, rng, robot, dr = self.cfg, self.rng, self.robot, self.dr
        self.clip[ids] = rng.integers(0, self.motions.num_clips, ids.size)
        lo, hi = cfg.dt_range
        self.dt[ids] = rng.uniform(lo, hi, ids.size)
        dur = (self.motions.lengths[self.clip[ids]] - 1) * FRAME_PERIOD
        self.playhead[ids] = np.floor(rng.uniform(0.0, cfg.random_start, ids.size) * dur / FRAME_PERIOD) * FRAME_PERIOD
        self.ticks[ids] = 0
        self.ticks_past_end[ids] = 0
        self.action[ids] = 0.0
        self.last_action[ids] = 0.0
        self.prev_action[ids] = 0.0
        self.prev_leg_target[ids] = robot.default_positions[self._leg]
        self.obs_builder.reset(ids)
        if self._leans is not None:
            for k in ids:
                self._leans[k].reset()
            self._up_des_prev[ids] = robot.default_positions[self._up]
            self._dup_des_prev[ids] = 0.0
        q_up, _, _ = self._reference()
        d = self._scratch
        for k in ids:
            if dr.enabled:
                self._randomize(int(k))
            mujoco.mj_resetData(self.model, d)
            qpos = self.robot_model.default_qpos()
            qpos[self._qidx[self._up]] = q_up[k]
            if dr.enabled:
                roll, pitch = rng.uniform(-dr.init_base_tilt, dr.init_base_tilt, 2)
                qpos[3:7] = [1.0, roll / 2, pitch / 2, 0.0]
                qpos[3:7] /= np.linalg.norm(qpos[3:7])
                d.qvel[0:2] = rng.uniform(-dr.init_base_velocity, dr.init_base_velocity, 2)
            d.qpos[:] = qpos
            mujoco.mj_kinematics(self.model, d)
            self.feet_z0[k] = [
                d.site_xpos[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, s)][2]
                for s in ("left_foot", "right_foot")
            ]
            st = np.zeros(self.nstate)
            mujoco.mj_getState(self.model, d, st, self._spec)
            self.state[k] = st
        self.prev_dq[ids] = 0.0
        self.prev_lin_vel[ids] = self.state[ids][:, self._qvel0 : self._qvel0 + 3]
        self.delay_steps[ids] = (
            (rng.uniform(*dr.action_delay, ids.size) / cfg.physics_dt).round().astype(int) if dr.enabled else 0
        )
        self.next_push[ids] = dr.push_interval if dr.enabled and dr.push_interval > 0 else np.inf
        self.next_disturb[ids] = dr.disturbance_interval if dr.enabled and dr.disturbance_interval > 0 else np.inf
        self.disturb_until[ids] = 0.0

    def _randomize(self, k: int) -> None:
        m, nom, rng, dr = self.models[k], self._nominal, self.rng, self.dr
        u = rng.uniform
        m.geom_friction[:] = nom["geom_friction"]
        m.geom_friction[:, 0] *= u(*dr.friction)
        m.body_mass[:] = nom["body_mass"] * u(*dr.link_mass_scale, size=m.nbody)
        m.body_inertia[:] = nom["body_inertia"] * u(*dr.link_inertia_scale, size=(m.nbody, 1))
        m.body_ipos[:] = nom["body_ipos"]
        m.body_mass[self.robot_model.base_body] += u(*dr.base_mass_delta)
        m.body_ipos[self.robot_model.torso_body] += u(-dr.com_displacement, dr.com_displacement, 3)
        palm = np.asarray(self.robot.hand_site_offset, dtype=np.float64)
        for b in self.robot.hand_bodies:
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b)
            hand = max(m.body_mass[bid] + u(*dr.hand_mass_delta), 0.05)
            load = u(*dr.payload_mass)  # >= 0 (DomainRandomization refuses a negative one)
            # the payload is a point mass at the palm, as `top eval --payload` puts it: the link's
            # CoM moves towards the palm (its inertia is left at the link's own)
            m.body_ipos[bid] = (hand * m.body_ipos[bid] + load * palm) / (hand + load)
            m.body_mass[bid] = hand + load
        kp_s = u(*dr.kp_scale, size=m.nu)
        kd_s = u(*dr.kd_scale, size=m.nu)
        m.actuator_gainprm[:] = nom["actuator_gainprm"]
        m.actuator_biasprm[:] = nom["actuator_biasprm"]
        m.actuator_gainprm[:, 0] *= kp_s
        m.actuator_biasprm[:, 1] *= kp_s
        m.actuator_biasprm[:, 2] *= kd_s
        # motor strength scales the torque the PD law produces (and its limit), not the gear: a
        # servo's gear also scales the joint angle it sees, which moved every setpoint by the same
        # factor (a 10 % strength draw bent the stance by 10 % and a stiff stance fell over it)
        strength = u(*dr.motor_strength, size=m.nu)
        m.actuator_gainprm[:, 0] *= strength
        m.actuator_biasprm[:, 1] *= strength
        m.actuator_biasprm[:, 2] *= strength
        m.actuator_forcerange[:] = nom["actuator_forcerange"] * strength[:, None]
        m.dof_damping[:] = nom["dof_damping"]
        m.dof_damping[6:] += u(*dr.joint_damping)

    # ------------------------------------------------------------------ step
    def observe(self, noise: bool = True):
        s = self.state
        q = s[:, self._qpos0 + self._qidx]
        dq = s[:, self._qvel0 + self._didx]
        quat = s[:, self._qpos0 + 3 : self._qpos0 + 7]
        ang = s[:, self._qvel0 + 3 : self._qvel0 + 6]  # base frame for a free joint
        dr = self.dr
        pg = projected_gravity_batch(quat)
        if noise and dr.enabled:
            r = self.rng
            q = q + r.uniform(-dr.obs_noise_q, dr.obs_noise_q, q.shape)
            dq = dq + r.uniform(-dr.obs_noise_dq, dr.obs_noise_dq, dq.shape)
            ang = ang + r.uniform(-dr.obs_noise_ang_vel, dr.obs_noise_ang_vel, ang.shape)
            pg = pg + r.uniform(-dr.obs_noise_gravity, dr.obs_noise_gravity, pg.shape)
        proprio = self.obs_builder.proprio(q, dq, pg, ang, self.action)
        q_up, dq_up, z = self._reference()
        ori = np.tile(IDENTITY_6D, (self.num_envs, 1))
        obs = self.obs_builder.build(proprio, ori, q_up, dq_up, z)
        height = s[:, self._qpos0 + 2 : self._qpos0 + 3]
        priv = np.concatenate(
            [s[:, self._qvel0 : self._qvel0 + 3], height, self.alpha[self.clip][:, None], self.dt[:, None]], axis=1
        ).astype(np.float32)
        return obs, np.concatenate([obs, priv], axis=1)

    def step(self, action: np.ndarray):
        cfg, robot, n = self.cfg, self.robot, self.num_envs
        action = np.clip(np.nan_to_num(np.asarray(action, dtype=np.float64), nan=0.0), -10.0, 10.0)
        self.prev_action = self.last_action
        self.last_action = self.action
        self.action = action
        # advance the playhead (control_period * 0.01 / dt of source time per tick)
        L = self.motions.lengths[self.clip]
        self.playhead = np.minimum(self.playhead + cfg.control_period * FRAME_PERIOD / self.dt, (L - 1) * FRAME_PERIOD)
        self.ticks_past_end = np.where(self._at_clip_end(), self.ticks_past_end + 1, 0)
        q_up, dq_up, _ = self._reference()
        leg_t = leg_targets(robot, action, cfg.action_scale)
        if self._leans is not None:
            leg_t = leg_t + self._lean_offsets()
        q_des = np.zeros((n, 27))
        dq_des = np.zeros((n, 27))
        q_des[:, self._up], dq_des[:, self._up] = q_up, dq_up
        if self._leans is not None:
            self._up_des_prev[:], self._dup_des_prev[:] = q_up, dq_up
        ctrl = np.zeros((n, self.substeps, self.model.nu + self.model.nv))
        for k in range(self.substeps):
            legs = np.where((k < self.delay_steps)[:, None], self.prev_leg_target, leg_t)
            q_des[:, self._leg] = legs
            ctrl[:, k, : self.model.nu] = servo_ctrl(q_des, dq_des, self._kp, self._kd, 0.0)
        self.prev_leg_target = leg_t
        # disturbances: base pushes (velocity impulses) and base torques
        t = self.ticks * cfg.control_period
        dr = self.dr
        push = t >= self.next_push
        if push.any():
            self.state[push, self._qvel0 : self._qvel0 + 2] += self.rng.uniform(
                -dr.push_velocity, dr.push_velocity, (push.sum(), 2)
            )
            if dr.push_ang_velocity > 0:
                self.state[push, self._qvel0 + 3 : self._qvel0 + 6] += self.rng.uniform(
                    -dr.push_ang_velocity, dr.push_ang_velocity, (push.sum(), 3)
                )
            self.next_push[push] += dr.push_interval
        start = t >= self.next_disturb
        if start.any():
            self.disturb[start] = self.rng.uniform(-dr.disturbance_torque, dr.disturbance_torque, (start.sum(), 3))
            self.disturb_until[start] = t[start] + dr.disturbance_duration
            self.next_disturb[start] += dr.disturbance_interval
        active = t < self.disturb_until
        ctrl[:, :, self.model.nu + 3 : self.model.nu + 6] = np.where(
            active[:, None, None], self.disturb[:, None, :], 0.0
        )

        st, sd = rollout.rollout(self.models, self.datas, self.state, ctrl, control_spec=self._ctrl_spec)
        self.state = st[:, -1].copy()
        sd = sd[:, -1]
        self.ticks += 1

        s = self.state
        finite = np.all(np.isfinite(s), axis=1)
        s[~finite] = 0.0
        quat = s[:, self._qpos0 + 3 : self._qpos0 + 7]
        quat = np.where(finite[:, None], quat, [1.0, 0, 0, 0])
        pg = projected_gravity_batch(quat)
        height = s[:, self._qpos0 + 2]
        tilt = np.arccos(np.clip(-pg[:, 2], -1.0, 1.0))
        fallen = ~finite | (height < robot.fall_min_base_height) | (tilt > robot.fall_max_tilt)
        timeout = self.ticks >= self.max_ticks
        if cfg.end_after_clip >= 0.0:
            timeout |= self.ticks_past_end * cfg.control_period >= cfg.end_after_clip - 1e-9
        dq = s[:, self._qvel0 + self._didx]

        def sens(name):
            a, dim = self._sensor[name]
            return sd[:, a : a + dim]

        feet_pos = np.stack([sens("left_foot_framepos"), sens("right_foot_framepos")], axis=1)
        feet_vel = np.stack([sens("left_foot_framelinvel"), sens("right_foot_framelinvel")], axis=1)
        torques = np.concatenate([sens(f"{nm}_force") for nm in robot.leg_joint_names], axis=1)
        x = R.RewardInputs(
            base_height=height,
            nominal_height=robot.default_base_height,
            projected_gravity=pg,
            base_lin_vel=s[:, self._qvel0 : self._qvel0 + 3],
            base_ang_vel=s[:, self._qvel0 + 3 : self._qvel0 + 6],
            feet_vel=feet_vel,
            feet_height=feet_pos[:, :, 2] - self.feet_z0,
            leg_q=s[:, self._qpos0 + self._qidx[self._leg]],
            leg_q_default=robot.default_positions[self._leg],
            action=self.action,
            last_action=self.last_action,
            leg_qacc=(dq[:, self._leg] - self.prev_dq[:, self._leg]) / cfg.control_period,
            leg_torque=torques,
            fallen=fallen,
            prev_base_lin_vel=self.prev_lin_vel,
            prev_action=self.prev_action,
            leg_dq=dq[:, self._leg],
        )
        reward, parts = R.compute(x, cfg.rewards)
        reward = np.nan_to_num(reward, nan=0.0, posinf=0.0, neginf=-1e3) * cfg.control_period
        self.prev_dq = dq
        self.prev_lin_vel = s[:, self._qvel0 : self._qvel0 + 3].copy()
        for k, v in parts.items():
            self.episode_sums.setdefault(k, np.zeros(n))
            self.episode_sums[k] += v * cfg.control_period
        done = fallen | timeout
        info = {"fallen": fallen, "timeout": timeout & ~fallen, "feet_pos": feet_pos, "com": sens("com").copy()}
        if done.any():
            ids = np.flatnonzero(done)
            self._update_curriculum(ids, fallen[ids])
            self._update_randomization_curriculum(fallen[ids])
            info["episode"] = {k: float(v[ids].mean() / cfg.episode_length) for k, v in self.episode_sums.items()}
            for v in self.episode_sums.values():
                v[ids] = 0.0
            self.reset(ids)
        obs, critic = self.observe()
        return obs, critic, reward.astype(np.float32), done, info

    def _lean_offsets(self) -> np.ndarray:
        """(num_envs, 12) leg-target offsets of each env's stance lean at the present state."""
        s = self.state
        q = s[:, self._qpos0 + self._qidx]
        dq = s[:, self._qvel0 + self._didx]
        quat = s[:, self._qpos0 + 3 : self._qpos0 + 7]
        q_des, dq_des = np.zeros((self.num_envs, 27)), np.zeros((self.num_envs, 27))
        q_des[:, self._up], dq_des[:, self._up] = self._up_des_prev, self._dup_des_prev
        q_des[:, self._leg] = self.prev_leg_target
        tau = pd_torque(q, dq, q_des, dq_des, self._kp, self._kd, np.zeros(27), self._torque_limit)
        return np.stack([lean.update(q[k], dq[k], tau[k], quat[k]) for k, lean in enumerate(self._leans)])

    def _update_curriculum(self, ids: np.ndarray, fell: np.ndarray) -> None:
        c = self.cfg.curriculum
        if not c.enabled:
            return
        for clip, f in zip(self.clip[ids], fell, strict=True):
            self.alpha[clip] = float(np.clip(self.alpha[clip] + (-c.step_down if f else c.step_up), 0.0, 1.0))

    def set_randomization_level(self, level: float) -> None:
        """Randomise the episodes that start from now on with the ranges scaled to ``level``."""
        self.dr = self.cfg.randomization.scaled(level)
        self.dr_level = float(level)

    def _update_randomization_curriculum(self, fell: np.ndarray) -> None:
        rc = self.cfg.randomization_curriculum
        if not rc.enabled:
            return
        self._dr_falls += int(np.count_nonzero(fell))
        self._dr_ended += len(fell)
        if self._dr_ended < rc.window:
            return
        rate = self._dr_falls / self._dr_ended
        self._dr_falls = self._dr_ended = 0
        if rate < rc.raise_below:
            self.set_randomization_level(min(1.0, self.dr_level + rc.step))
        elif rate > rc.lower_above:
            self.set_randomization_level(max(0.0, self.dr_level - rc.step))
