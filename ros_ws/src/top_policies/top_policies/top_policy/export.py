"""ONNX export of TOP with metadata beside it."""

from __future__ import annotations

import os

import onnx

from top_core.config import to_dict
from top_policies.model_metadata import POLICY_FILE, prop_value, sha256_file, write_metadata
from top_policies.top_policy.guide import GUIDE_LOOKAHEAD


def export(runner, env, cfg, out_dir: str) -> dict:
    runner.export_policy_to_onnx(out_dir, POLICY_FILE)
    path = os.path.join(out_dir, POLICY_FILE)
    robot = env.lower.robot
    lower_onnx = os.path.join(cfg.lower_policy, POLICY_FILE)
    encoder_onnx = os.path.join(cfg.encoder, "encoder.onnx")
    # the encoder whose z this TOP was trained on: runtimes refuse z from another one
    encoder_id = sha256_file(encoder_onnx)[:16] if env.latent_dim and os.path.exists(encoder_onnx) else ""
    meta = {
        "kind": "top_policy",
        "robot": robot.name,
        "upper_joint_names": list(robot.upper_joint_names),
        "default_positions": [float(x) for x in robot.default_positions],
        "control_period": cfg.env.lower.control_period,
        "horizon": cfg.env.horizon,
        "k": cfg.env.k,
        "weight_order": cfg.env.weight_order,
        "latent_dim": env.latent_dim,
        "use_latent": cfg.env.lower.use_latent,
        "obs_dim": env.num_obs,
        "observation": [
            "goal (6D orientation, upper target - default, 0.1 upper target velocity)",
            "latent z",
            "lower-body proprio (72)",
            "previous chunk as actions (N)",
            "previous dt as action (1)",
        ]
        + (["speed-limit guide chunk as actions (N)"] if env.guide is not None else []),
        "action": (
            "a in [-1, 1]^N -> dt = 0.01 + 0.045 (a + 1)"
            if env.guide is None
            else "a in [-1, 1]^N -> dt = clip(guide * 10^a, 0.01, 0.1)"
        ),
        "guide": cfg.env.guide,
        "guide_lookahead": GUIDE_LOOKAHEAD,
        "lower_policy_id": sha256_file(lower_onnx)[:16] if os.path.exists(lower_onnx) else cfg.lower_policy,
        "leg_gains": cfg.env.lower.leg_gains,
        "encoder_id": encoder_id,
        "encoder": os.path.basename(os.path.normpath(cfg.encoder)) if env.latent_dim else "",
        "iteration": runner.current_learning_iteration,
        "config": to_dict(cfg),
    }
    model = onnx.load(path)
    for k in ("kind", "robot", "obs_dim", "horizon"):
        p = model.metadata_props.add()
        p.key, p.value = k, prop_value(meta[k], "str")
    onnx.save(model, path)
    if os.path.exists(path + ".data"):
        os.remove(path + ".data")
    return write_metadata(path, meta)
