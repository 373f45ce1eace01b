"""The simulated G1 as a plain class: physics, PD law at every physics step, command
merging and validation, watchdog, fall detection, faults and disturbances. No ROS here:
the sim_bridge node only converts messages to calls on this class and back.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from top_core.contacts import non_foot_ground_contact, stability_from_data
from top_core.errors import InvalidInputError
from top_core.model import RobotModel
from top_core.pd import pd_torque
from top_core.robots import get_robot
from top_core.rotations import tilt_angle
from top_core.stability import StabilityMetrics
from top_sim_bridge.config import SimConfig

_BAD_STATE_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQACC),
    ]
)

WATCHDOG_OK, WATCHDOG_DAMPING, WATCHDOG_HOLD, WATCHDOG_RECOVERING = 0, 1, 2, 3

REJECT_NON_FINITE = "non_finite"
REJECT_UNKNOWN_JOINT = "unknown_joint"
REJECT_LENGTH = "length_mismatch"
REJECT_RANGE = "out_of_range"


@dataclass(frozen=True)
class CommandResult:
    accepted: bool
    reason: str = ""  # one of the REJECT_* codes when rejected
    detail: str = ""  # human-readable explanation naming the problem
    clamped: int = 0  # targets clamped to joint limits


@dataclass(frozen=True)
class RobotState:
    """What a real robot's state estimator publishes (control order)."""

    time: float
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    base_quat: np.ndarray  # w, x, y, z (IMU orientation)
    base_ang_vel: np.ndarray  # rad/s, base frame (gyro)
    base_lin_acc: np.ndarray  # m/s^2, base frame (accelerometer, includes gravity)
    # ground truth, for metrics and tests only
    base_pos: np.ndarray
    base_lin_vel: np.ndarray  # world frame
    base_ang_vel_world: np.ndarray


class Simulator:
    def __init__(self, config: SimConfig | None = None):
        self.config = config or SimConfig()
        self.robot = get_robot(self.config.robot)
        self.robot_model = RobotModel.build(
            self.robot,
            timestep=self.config.timestep,
            payload_kg=self.config.payload_kg,
            fixed_base=self.config.fixed_base,
        )
        self.model = self.robot_model.model
        self._nominal = {
            "friction": self.model.geom_friction.copy(),
            "mass": self.model.body_mass.copy(),
            "inertia": self.model.body_inertia.copy(),
            "ipos": self.model.body_ipos.copy(),
        }
        self.data = mujoco.MjData(self.model)
        n = self.robot.num_joints
        self._n = n
        self.counters = {REJECT_NON_FINITE: 0, REJECT_UNKNOWN_JOINT: 0, REJECT_LENGTH: 0, REJECT_RANGE: 0, "clamped": 0}
        self._name_to_idx = {name: i for i, name in enumerate(self.robot.joint_names)}
        self._rng = np.random.default_rng(self.config.randomization.seed)
        self.episode_id = 0
        self._cmd_q = np.zeros(n)
        self._cmd_dq = np.zeros(n)
        self._cmd_kp = np.zeros(n)
        self._cmd_kd = np.zeros(n)
        self._cmd_ff = np.zeros(n)
        self.reset()

    # ------------------------------------------------------------------ lifecycle
    def reset(self, clear_fault: bool = True) -> int:
        """Standing pose, new episode. Returns the new episode id."""
        if self.episode_id > 0 or self.config.randomization != type(self.config.randomization)():
            self._randomize()
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.robot_model.default_qpos()
        mujoco.mj_forward(self.model, self.data)
        self._bad_seen = self.data.warning.number[_BAD_STATE_WARNINGS].copy()
        n = self._n
        self._cmd_q[:] = self.robot.default_positions
        self._cmd_dq[:] = 0.0
        self._cmd_kp[:] = self.robot.kp
        self._cmd_kd[:] = self.robot.kd
        self._cmd_ff[:] = 0.0
        self._cmd_time = np.full(n, -np.inf)  # sim time of the newest command per joint
        self._recover_start = np.full(n, -np.inf)
        self._was_stale = np.zeros(n, dtype=bool)
        self._tau = np.zeros(n)
        self._force_until = -1.0
        self._force = np.zeros(3)
        self._next_push = self.config.randomization.push_interval or np.inf
        self.physics_steps = 0
        self.fallen = False
        self.fall_reason = ""
        if clear_fault or not getattr(self, "fault", False):
            self.fault = False
            self.fault_reason = ""
        self.episode_id += 1
        self.fault_before_reset = False
        return self.episode_id

    def _randomize(self) -> None:
        r = self.config.randomization
        m, nom, rng = self.model, self._nominal, self._rng

        def u(lo_hi):
            return rng.uniform(*lo_hi)

        m.geom_friction[:] = nom["friction"]
        m.geom_friction[:, 0] *= u(r.friction_range)
        m.body_mass[:] = nom["mass"] * u(r.link_mass_scale)
        m.body_inertia[:] = nom["inertia"]
        m.body_ipos[:] = nom["ipos"]
        m.body_mass[self.robot_model.base_body] += u(r.base_mass_delta)
        m.body_ipos[self.robot_model.torso_body] += rng.uniform(*r.com_displacement, size=3)
        self._strength = u(r.motor_strength_scale)
        self._kp_scale = u(r.kp_scale)
        self._kd_scale = u(r.kd_scale)

    @property
    def time(self) -> float:
        return float(self.data.time)

    # ------------------------------------------------------------------ commands
    def set_command(
        self,
        names: Sequence[str],
        position: Sequence[float],
        velocity: Sequence[float] = (),
        kp: Sequence[float] = (),
        kd: Sequence[float] = (),
        effort: Sequence[float] = (),
    ) -> CommandResult:
        """Validate and merge a joint command by name. Nothing reaches the physics on rejection."""
        res, checked = self.check_command(names, position, velocity, kp, kd, effort)
        if checked is not None:
            self.apply_command(checked)
        return res

    def check_command(
        self,
        names: Sequence[str],
        position: Sequence[float],
        velocity: Sequence[float] = (),
        kp: Sequence[float] = (),
        kd: Sequence[float] = (),
        effort: Sequence[float] = (),
    ) -> tuple[CommandResult, dict | None]:
        """Validate a joint command (a rejection is counted): the result, and on acceptance what
        ``apply_command`` merges. Nothing changes in the simulation."""
        n = len(names)
        arrays = {"position": position, "velocity": velocity, "kp": kp, "kd": kd, "effort": effort}
        for key, arr in arrays.items():
            required = key == "position"
            if (len(arr) != n) and (required or len(arr) != 0):
                return self._reject(
                    REJECT_LENGTH,
                    f"{key} has {len(arr)} values for {n} joint names"
                    + ("" if required else " (use 0 values for defaults)"),
                ), None
        unknown = [nm for nm in names if nm not in self._name_to_idx]
        if unknown:
            return self._reject(
                REJECT_UNKNOWN_JOINT, f"unknown joint name(s) {unknown}; valid: {list(self.robot.joint_names)}"
            ), None
        if len(set(names)) != n:
            return self._reject(REJECT_LENGTH, f"duplicate joint names in {list(names)}"), None
        vals = {k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()}
        for key, v in vals.items():
            if not np.all(np.isfinite(v)):
                return self._reject(REJECT_NON_FINITE, f"{key} contains NaN or infinite values: {v.tolist()}"), None
        for key in ("kp", "kd"):
            if len(vals[key]) and not np.all(vals[key] >= 0.0):
                return self._reject(REJECT_RANGE, f"{key} must be >= 0, got {vals[key].tolist()}"), None
        idx = np.array([self._name_to_idx[nm] for nm in names], dtype=np.int64)
        lo, hi = self.robot.lower_limits[idx], self.robot.upper_limits[idx]
        q = np.clip(vals["position"], lo, hi)
        clamped = int(np.count_nonzero(q != vals["position"]))
        return CommandResult(True, clamped=clamped), {"idx": idx, "q": q, "vals": vals, "clamped": clamped}

    def apply_command(self, checked: dict) -> None:
        """Merge a command that ``check_command`` accepted."""
        idx, q, vals = checked["idx"], checked["q"], checked["vals"]
        self.counters["clamped"] += checked["clamped"]
        self._cmd_q[idx] = q
        self._cmd_dq[idx] = vals["velocity"] if len(vals["velocity"]) else 0.0
        self._cmd_kp[idx] = vals["kp"] if len(vals["kp"]) else self.robot.kp[idx]
        self._cmd_kd[idx] = vals["kd"] if len(vals["kd"]) else self.robot.kd[idx]
        self._cmd_ff[idx] = vals["effort"] if len(vals["effort"]) else 0.0
        now = self.time
        stale = self._stale_mask(now)[idx] & np.isfinite(self._cmd_time[idx])
        self._recover_start[idx[stale]] = now
        self._cmd_time[idx] = now

    def _reject(self, reason: str, detail: str) -> CommandResult:
        self.counters[reason] += 1
        return CommandResult(False, reason, detail)

    def _stale_mask(self, now: float) -> np.ndarray:
        return (now - self._cmd_time) > self.config.watchdog_timeout

    # ------------------------------------------------------------------ control law
    def _torques(self) -> np.ndarray:
        d, rm, robot, cfg = self.data, self.robot_model, self.robot, self.config
        q = d.qpos[rm.qpos_idx]
        dq = d.qvel[rm.dof_idx]
        if cfg.controller == "hold":
            return pd_torque(
                q, dq, robot.default_positions, 0.0, robot.hold_kp, robot.hold_kd, 0.0, robot.torque_limits
            )
        now = d.time
        kp_s = getattr(self, "_kp_scale", 1.0)
        kd_s = getattr(self, "_kd_scale", 1.0)
        cmd = pd_torque(
            q,
            dq,
            self._cmd_q,
            self._cmd_dq,
            self._cmd_kp * kp_s,
            self._cmd_kd * kd_s,
            self._cmd_ff,
            robot.torque_limits,
        ) * getattr(self, "_strength", 1.0)
        never = ~np.isfinite(self._cmd_time)
        stale = self._stale_mask(now) & ~never
        ramp = None
        if cfg.recovery_time > 0.0:
            a = np.clip((now - self._recover_start) / cfg.recovery_time, 0.0, 1.0)
            ramp = (a < 1.0) & ~stale & ~never
        if not never.any() and not stale.any() and (ramp is None or not ramp.any()):
            return cmd  # the common case: every joint commanded, fresh, not recovering
        hold = pd_torque(q, dq, robot.default_positions, 0.0, robot.hold_kp, robot.hold_kd, 0.0, robot.torque_limits)
        if cfg.stale_mode == "damping":
            safe = pd_torque(q, dq, q, 0.0, 0.0, cfg.damping_kd, 0.0, robot.torque_limits)
        else:
            safe = hold
        # Joints never commanded hold the default pose, so the robot stands up before any policy runs.
        tau = np.where(never, hold, np.where(stale, safe, cmd))
        if ramp is not None:
            tau = np.where(ramp, (1.0 - a) * safe + a * cmd, tau)
        return tau

    def watchdog_state(self) -> int:
        if self.config.controller == "hold":
            return WATCHDOG_OK
        now = self.time
        commanded = np.isfinite(self._cmd_time)
        if np.any(self._stale_mask(now) & commanded):
            return WATCHDOG_DAMPING if self.config.stale_mode == "damping" else WATCHDOG_HOLD
        if self.config.recovery_time > 0.0 and np.any(
            commanded & (now - self._recover_start < self.config.recovery_time)
        ):
            return WATCHDOG_RECOVERING
        return WATCHDOG_OK

    def command_age(self) -> float:
        t = self._cmd_time[np.isfinite(self._cmd_time)]
        return float(self.time - t.min()) if len(t) else -1.0

    # ------------------------------------------------------------------ stepping
    def step_control_period(self) -> None:
        """Advance one control period (substeps physics steps), PD evaluated at every step."""
        if self.fault:
            return
        d, m = self.data, self.model
        for _ in range(self.config.substeps):
            self._apply_disturbances()
            self._tau = self._torques()
            d.ctrl[:] = self._tau
            t_before = d.time
            mujoco.mj_step(m, d)
            self.physics_steps += 1
            # NOTE: MuJoCo silently resets the state when it meets NaN/inf (mj_checkPos/Vel/Acc)
            # and only bumps a warning counter: treat that as a fault, never as a quiet reset.
            # one vector read per step (d.warning.number), not one Python object per warning
            new_bad = d.warning.number[_BAD_STATE_WARNINGS] > self._bad_seen
            if new_bad.any() or not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
                bad = _BAD_STATE_WARNINGS[new_bad]
                names = ", ".join(mujoco.mjtWarning(int(w)).name for w in bad) or "non-finite qpos/qvel"
                self.fault = True
                self.fault_reason = (
                    f"non-finite physics state at t={t_before:.3f} s (step {self.physics_steps}: {names})"
                )
                return
        self._update_fall()

    def _apply_disturbances(self) -> None:
        d = self.data
        b = self.robot_model.base_body
        d.xfrc_applied[b, :3] = self._force if d.time < self._force_until else 0.0
        if d.time >= self._next_push and self.robot_model.free_base:
            v = self.config.randomization.push_velocity
            d.qvel[0:2] += self._rng.uniform(-v, v, size=2)
            self._next_push += self.config.randomization.push_interval

    def push(
        self, delta_velocity: Sequence[float] = (0, 0, 0), force: Sequence[float] = (0, 0, 0), duration: float = 0.0
    ) -> None:
        dv = np.asarray(delta_velocity, dtype=np.float64)
        f = np.asarray(force, dtype=np.float64)
        if dv.shape != (3,) or f.shape != (3,) or not (np.all(np.isfinite(dv)) and np.all(np.isfinite(f))):
            raise InvalidInputError(f"push needs finite 3-vectors, got delta_velocity={dv.tolist()} force={f.tolist()}")
        if not self.robot_model.free_base:
            raise InvalidInputError("push: the base is fixed (fixed_base=True)")
        if not (0.0 <= duration <= 10.0):
            raise InvalidInputError(f"push duration={duration} s is outside [0, 10]")
        self.data.qvel[0:3] += dv
        self._force = f
        self._force_until = self.time + duration

    def _update_fall(self) -> None:
        if self.fallen or not self.robot_model.free_base:
            return
        d, rm, robot = self.data, self.robot_model, self.robot
        if d.qpos[2] < robot.fall_min_base_height:
            self.fallen, self.fall_reason = True, "base_height"
        elif tilt_angle(d.qpos[3:7]) > robot.fall_max_tilt:
            self.fallen, self.fall_reason = True, "base_tilt"
        elif non_foot_ground_contact(rm, d):
            self.fallen, self.fall_reason = True, "body_contact"

    # ------------------------------------------------------------------ outputs
    def state(self) -> RobotState:
        d, rm = self.data, self.robot_model
        gyro = d.sensordata[rm.imu_gyro_adr : rm.imu_gyro_adr + 3].copy()
        acc = d.sensordata[rm.imu_acc_adr : rm.imu_acc_adr + 3].copy()
        return RobotState(
            time=self.time,
            q=d.qpos[rm.qpos_idx].copy(),
            dq=d.qvel[rm.dof_idx].copy(),
            tau=self._tau.copy(),
            base_quat=d.xquat[rm.base_body].copy(),
            base_ang_vel=gyro,
            base_lin_acc=acc,
            base_pos=d.xpos[rm.base_body].copy(),
            base_lin_vel=d.qvel[0:3].copy() if rm.free_base else np.zeros(3),
            base_ang_vel_world=d.qvel[3:6].copy() if rm.free_base else np.zeros(3),
        )

    def stability(self) -> StabilityMetrics:
        return stability_from_data(self.robot_model, self.data)

    def mujoco_warnings(self) -> int:
        return int(self.data.warning.number.sum())

    def state_hash(self) -> str:
        """Bit-exact fingerprint of the physics state (for determinism checks)."""
        d = self.data
        h = hashlib.sha256()
        for a in (d.qpos, d.qvel, d.act, d.ctrl):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(np.float64(d.time).tobytes())
        return h.hexdigest()
