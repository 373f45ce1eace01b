"""onnxruntime inference of the lower-body policy (no torch), with verified metadata (policy.json)."""

from __future__ import annotations

import os

import numpy as np
import onnxruntime as ort

from top_core.robots.description import RobotDescription
from top_policies.model_metadata import POLICY_FILE, check_session_props, load_policy_metadata


def session(path: str) -> ort.InferenceSession:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    return ort.InferenceSession(path, sess_options=opts, providers=["CPUExecutionProvider"])


class LowerBodyRuntime:
    def __init__(self, model_dir: str, robot: RobotDescription, control_period: float):
        self.path = os.path.join(model_dir, POLICY_FILE)
        self.meta = load_policy_metadata(
            model_dir,
            {
                "kind": "lower_body_policy",
                "robot": robot.name,
                "joint_names": list(robot.joint_names),
                "leg_joint_names": list(robot.leg_joint_names),
                "upper_joint_names": list(robot.upper_joint_names),
                "default_positions": [float(x) for x in robot.default_positions],
                "control_period": control_period,
            },
            required=("action_scale", "history"),
        )
        self.sess = session(self.path)
        check_session_props(self.sess, self.meta, self.path, encoding="str")
        self._in = self.sess.get_inputs()[0].name
        self.obs_dim = int(self.meta["obs_dim"])
        self.action_scale = float(self.meta["action_scale"])
        # the legs' PD gains the policy was trained with; metadata without the key means the
        # robot's "policy" gains (the committed models/lower_body)
        self.leg_gains = str(self.meta.get("leg_gains", "policy"))
        kp, kd = robot.gains(self.leg_gains)
        self.leg_kp, self.leg_kd = kp[robot.leg_indices], kd[robot.leg_indices]
        # the encoder whose z it was trained on: its id ("" for a policy without z or exported
        # before the key) and its folder as trained
        self.encoder_id = str(self.meta.get("encoder_id", ""))
        self.encoder = str(self.meta.get("config", {}).get("encoder") or "")

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32).reshape(1, self.obs_dim)
        return self.sess.run(None, {self._in: x})[0].reshape(-1)
