"""ONNX export of the lower-body policy: observation normaliser folded in, metadata beside it."""

from __future__ import annotations

import os

import onnx

from top_core.config import to_dict
from top_policies.model_metadata import POLICY_FILE, prop_value, sha256_file, write_metadata


def export(runner, env, cfg, out_dir: str) -> dict:
    runner.export_policy_to_onnx(out_dir, POLICY_FILE)
    path = os.path.join(out_dir, POLICY_FILE)
    robot = env.robot
    layout = env.obs_builder.layout
    encoder_id = ""
    if cfg.env.use_latent:
        enc = os.path.join(cfg.encoder, "encoder.onnx")
        encoder_id = sha256_file(enc)[:16] if os.path.exists(enc) else ""
    meta = {
        "kind": "lower_body_policy",
        "robot": robot.name,
        "joint_names": list(robot.joint_names),
        "leg_joint_names": list(robot.leg_joint_names),
        "upper_joint_names": list(robot.upper_joint_names),
        "default_positions": [float(x) for x in robot.default_positions],
        "action_scale": cfg.env.action_scale,
        "leg_gains": cfg.env.leg_gains,
        "control_period": cfg.env.control_period,
        "observation": layout.describe(),
        "obs_dim": layout.dim,
        "latent_dim": layout.latent_dim,
        "history": layout.history,
        "use_latent": cfg.env.use_latent,
        "encoder_id": encoder_id,
        "iteration": runner.current_learning_iteration,
        "normalization": "observation normaliser folded into the graph",
        "config": to_dict(cfg),
    }
    model = onnx.load(path)
    for k in ("kind", "robot", "obs_dim", "control_period"):
        p = model.metadata_props.add()
        p.key, p.value = k, prop_value(meta[k], "str")
    onnx.save(model, path)  # weights embedded: one file, one hash
    data = path + ".data"
    if os.path.exists(data):
        os.remove(data)
    return write_metadata(path, meta)
