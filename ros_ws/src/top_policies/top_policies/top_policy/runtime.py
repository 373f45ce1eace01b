"""onnxruntime inference of TOP (no torch): builds its observation from what the node has
(the robot state messages and the playhead's reference) and returns a dt chunk."""

from __future__ import annotations

import os

import numpy as np

from top_core.errors import InvalidInputError
from top_core.robots.description import RobotDescription
from top_policies.lower_body.observation import ObservationBuilder, projected_gravity_batch
from top_policies.lower_body.runtime import session
from top_policies.model_metadata import POLICY_FILE, check_session_props, load_policy_metadata
from top_policies.top_policy.env import action_to_dt, dt_to_action
from top_policies.top_policy.guide import GUIDE_LOOKAHEAD, parse_guide, residual_to_dt


class TopPolicyRuntime:
    def __init__(self, model_dir: str, robot: RobotDescription, control_period: float, horizon: int | None = None):
        self.path = os.path.join(model_dir, POLICY_FILE)
        expected = {
            "kind": "top_policy",
            "robot": robot.name,
            "upper_joint_names": list(robot.upper_joint_names),
            "control_period": control_period,
        }
        if horizon is not None:
            expected["horizon"] = horizon
        self.meta = load_policy_metadata(model_dir, expected, required=("horizon",))
        self.robot = robot
        self.horizon = int(self.meta["horizon"])
        self.latent_dim = int(self.meta["latent_dim"])
        # the id of the encoder whose z it was trained on ("" in models exported before the key)
        self.encoder_id = str(self.meta.get("encoder_id", ""))
        # a guided TOP (metadata "guide": "speed_limit:<V>") acts as a residual over the speed-limit
        # chunk of the reference ahead; models without the key use the original timing
        v = parse_guide(self.meta.get("guide", "original"))
        self.guide = None
        if v is not None:
            from top_core.retiming.retimers import SpeedLimit

            self.guide = SpeedLimit(
                v, self.horizon, control_period, float(self.meta.get("guide_lookahead", GUIDE_LOOKAHEAD))
            )
        self.sess = session(self.path)
        check_session_props(self.sess, self.meta, self.path, encoding="str")
        self._in = self.sess.get_inputs()[0].name
        self._proprio = ObservationBuilder(robot, batch=1, history=0, latent_dim=0)
        self.reset()

    def reset(self) -> None:
        self.last_chunk = np.full(self.horizon, 0.01)
        self.last_dt = 0.01
        self.no_action = np.zeros(12)  # s_t excludes the lower body's action (see env.py)

    def observation(self, q, dq, quat, gyro, target_q, target_dq, target_ori6d, z, guide_chunk=None) -> np.ndarray:
        r = self.robot
        proprio = self._proprio.proprio(
            np.asarray(q)[None],
            np.asarray(dq)[None],
            projected_gravity_batch(np.asarray(quat, dtype=np.float64)[None]),
            np.asarray(gyro)[None],
            self.no_action[None],
        )[0]
        goal = np.concatenate(
            [target_ori6d, np.asarray(target_q) - r.default_positions[r.upper_indices], 0.1 * np.asarray(target_dq)]
        )
        parts = (
            [goal]
            + ([np.asarray(z, dtype=np.float64)] if self.latent_dim else [])
            + [proprio, dt_to_action(self.last_chunk), [dt_to_action(self.last_dt)]]
        )
        if self.guide is not None:
            parts.append(dt_to_action(guide_chunk))
        return np.concatenate(parts).astype(np.float32)[None]

    def chunk(self, obs: np.ndarray, guide_chunk=None) -> np.ndarray:
        a = self.sess.run(None, {self._in: obs})[0].reshape(-1)
        if a.size != self.horizon or not np.all(np.isfinite(a)):
            raise InvalidInputError(f"{self.path}: policy returned {a.size} values (need {self.horizon}) or non-finite")
        c = action_to_dt(a) if self.guide is None else residual_to_dt(a, guide_chunk)
        self.last_chunk = c
        return c

    def predict(self, context: dict) -> np.ndarray:
        """dt chunk from a time-optimizer context: {"state": RobotState-like, "playhead": Playhead, ...}."""
        st = context["state"]
        ph = context["playhead"]
        buf = ph.buffer
        i = min(int(round(ph.time / buf.frame_period)), len(buf) - 1)
        tq, tdq = buf.positions[i], buf.velocities[i] * (buf.frame_period / self.last_dt)
        z = buf.latents[i] if self.latent_dim else None
        if self.latent_dim and z is None:
            raise InvalidInputError("TOP needs the reference latent z (use /reference/clip)")
        g = self.guide.chunk(buf, ph.time) if self.guide is not None else None
        obs = self.observation(st.q, st.dq, st.base_quat, st.base_ang_vel, tq, tdq, buf.orientations[i], z, g)
        return self.chunk(obs, g)
