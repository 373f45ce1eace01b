"""ONNX export of the motion prior with its metadata.

Files written into ``model_dir``:

- ``encoder.onnx``: input ``window`` (batch, 2W+1, D) float32 in physical units (frame layout
  of ``features``), output ``z_mean`` (batch, latent) - the posterior mean only. The relative
  root and the normalisation are folded into the graph.
- ``decoder.onnx``: input ``z`` (batch, latent), output ``frames`` (batch, 2W+1, O): 6D
  orientation (orthonormalised), q (rad), dq (rad/s).
- ``metadata.json``: joint order, window, periods, latent size, statistics, robot, training
  command, parameter counts and the sha256 of both .onnx files.

Every metadata field except the file hashes is also stored in each .onnx file's
``metadata_props`` (one JSON-encoded value per key), so a model file carries its contract
even when separated from metadata.json.

NOTE: a file cannot carry its own sha256 (writing the hash changes the file), so the hashes
live in metadata.json only; the runtime checks the file against them and checks that the
file's metadata_props agree with metadata.json (``top_policies.model_metadata``).
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import torch
from torch import nn

from top_core.config import to_dict
from top_core.robots import RobotDescription
from top_policies.model_metadata import prop_value, sha256_file, write_json
from top_policies.vae.config import VaeConfig
from top_policies.vae.model import MotionVAE, count_parameters
from top_policies.vae.runtime import FORMAT, METADATA_FILE

OPSET = 17
ENCODER_FILE = "encoder.onnx"
DECODER_FILE = "decoder.onnx"


class EncoderGraph(nn.Module):
    """Raw window -> posterior mean (what the runtime needs)."""

    def __init__(self, vae: MotionVAE):
        super().__init__()
        self.vae = vae

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        return self.vae.encode(self.vae.preprocess(window))[0]


class DecoderGraph(nn.Module):
    """Latent -> raw frames (orientation, q, dq)."""

    def __init__(self, vae: MotionVAE):
        super().__init__()
        self.vae = vae

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.vae.postprocess(self.vae.decode(z))


def _onnx_export(module: nn.Module, example: torch.Tensor, path: str, in_name: str, out_name: str) -> None:
    kwargs = dict(
        input_names=[in_name],
        output_names=[out_name],
        opset_version=OPSET,
        dynamic_axes={in_name: {0: "batch"}, out_name: {0: "batch"}},
    )
    with warnings.catch_warnings():
        # The TorchScript exporter is deprecated in torch >= 2.9 but exact, fast and dependency-free here.
        warnings.simplefilter("ignore")
        try:
            torch.onnx.export(module, (example,), path, dynamo=False, **kwargs)
        except TypeError:  # a torch without the legacy exporter
            kwargs["opset_version"] = 18
            torch.onnx.export(module, (example,), path, dynamo=True, **kwargs)


def build_metadata(vae: MotionVAE, cfg: VaeConfig, robot: RobotDescription, command: str) -> dict:
    lay = vae.layout
    enc_params = count_parameters(vae.encoder) + count_parameters(vae.to_stats)
    return {
        "format": FORMAT,
        "robot": robot.name,
        "joint_names": list(robot.upper_joint_names),
        "window_half": vae.window_half,
        "window_frames": vae.frames,
        "control_period": cfg.data.control_period,
        "source_period": cfg.data.source_period,
        "latent_dim": vae.latent_dim,
        "input": {
            "name": "window",
            "shape": ["batch", vae.frames, lay.dim],
            "layout": lay.describe(),
            "units": "root m, theta 6D (column-major first two columns), q rad, dq rad/s",
        },
        "output": {"name": "z_mean", "shape": ["batch", vae.latent_dim]},
        "decoder": {
            "file": DECODER_FILE,
            "input": "z",
            "output": "frames",
            "shape": ["batch", vae.frames, lay.out_dim],
            "layout": "theta 6D, q rad, dq rad/s",
        },
        "normalization": {
            "folded_into_graph": True,
            "root": "relative to the window centre frame, then (x - mean) / std",
            "orientation": "not normalised (mean 0, std 1)",
            "mean": [round(float(v), 9) for v in vae.mean.tolist()],
            "std": [round(float(v), 9) for v in vae.std.tolist()],
        },
        "parameters": {"encoder": enc_params, "total": count_parameters(vae)},
        "training_command": command,
        "config": to_dict(cfg),
    }


def export_model(vae: MotionVAE, cfg: VaeConfig, robot: RobotDescription, model_dir: str, command: str = "") -> dict:
    """Write encoder.onnx, decoder.onnx and metadata.json; return the metadata."""
    import onnx

    os.makedirs(model_dir, exist_ok=True)
    vae = vae.eval()
    meta = build_metadata(vae, cfg, robot, command)
    props = {k: prop_value(v, "json") for k, v in meta.items()}
    window = torch.zeros(1, vae.frames, vae.layout.dim)
    window[..., vae.layout.orientation] = torch.tensor([1.0, 0, 0, 0, 1.0, 0])
    z = torch.zeros(1, vae.latent_dim)
    for module, example, name, i, o in (
        (EncoderGraph(vae), window, ENCODER_FILE, "window", "z_mean"),
        (DecoderGraph(vae), z, DECODER_FILE, "z", "frames"),
    ):
        path = os.path.join(model_dir, name)
        with torch.no_grad():
            _onnx_export(module, example, path, i, o)
        model = onnx.load(path)
        del model.metadata_props[:]
        for k, v in props.items():
            model.metadata_props.add(key=k, value=v)
        model.producer_name = "top_policies.vae"
        onnx.checker.check_model(model)
        onnx.save(model, path)
    meta["sha256"] = sha256_file(os.path.join(model_dir, ENCODER_FILE))
    meta["decoder_sha256"] = sha256_file(os.path.join(model_dir, DECODER_FILE))
    write_json(os.path.join(model_dir, METADATA_FILE), meta, indent=1, final_newline=True)
    return meta


def parity_error(vae: MotionVAE, model_dir: str, windows: np.ndarray) -> float:
    """Largest |torch - onnxruntime| of the encoder mean over ``windows`` (N, 2W+1, D)."""
    from top_policies.vae.runtime import EncoderRuntime

    rt = EncoderRuntime(model_dir)
    with torch.no_grad():
        ref = EncoderGraph(vae.eval())(torch.as_tensor(windows, dtype=torch.float32)).numpy()
    return float(np.max(np.abs(rt.encode(windows) - ref)))
