"""ONNX export: torch/onnxruntime parity, metadata, and the runtime's refusals."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from top_core.errors import InvalidInputError, ModelFileError, ModelMetadataError
from top_core.robots import get_robot
from top_policies.vae.config import ModelConfig, VaeConfig
from top_policies.vae.data import frame_statistics, synthetic_clips
from top_policies.vae.export import DecoderGraph, EncoderGraph, export_model, parity_error
from top_policies.vae.features import build_frames, clip_windows
from top_policies.vae.model import MotionVAE
from top_policies.vae.runtime import DecoderRuntime, EncoderRuntime

torch.set_num_threads(1)
ROBOT = get_robot()
W = 4


def windows(n_clips=2, seed=0) -> np.ndarray:
    clips = synthetic_clips(ROBOT.upper_joint_names, ROBOT.default_positions[ROBOT.upper_indices], n_clips, 60, seed)
    frames = [build_frames(c["positions"], c["velocities"], root=[0.1, -0.2, 0.78]) for c in clips]
    return np.concatenate([clip_windows(f, W, 2) for f in frames]).astype(np.float32)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    torch.manual_seed(0)
    vae = MotionVAE(ModelConfig(window_half=W, latent_dim=16, channels=(16, 16, 16, 16)))
    from top_policies.vae.data import as_clip_arrays

    clips = [
        as_clip_arrays(c, ROBOT.upper_joint_names)
        for c in synthetic_clips(ROBOT.upper_joint_names, ROBOT.default_positions[ROBOT.upper_indices], 3, 60)
    ]
    vae.set_statistics(*frame_statistics(clips, vae.layout))
    d = str(tmp_path_factory.mktemp("model"))
    meta = export_model(vae, VaeConfig(model=vae.cfg), ROBOT, d, command="top train vae --test")
    return vae.eval(), d, meta


def copy_model(src: str, dst) -> str:
    d = str(dst / "m")
    shutil.copytree(src, d)
    return d


def edit_metadata(d: str, **changes) -> None:
    path = os.path.join(d, "metadata.json")
    meta = json.load(open(path))
    meta.update(changes)
    json.dump(meta, open(path, "w"))


def test_encoder_parity_with_torch(exported):
    vae, d, _ = exported
    x = windows()
    rt = EncoderRuntime(d)
    with torch.no_grad():
        ref = EncoderGraph(vae)(torch.from_numpy(x)).numpy()
    z = rt.encode(x)
    assert z.shape == (x.shape[0], 16)
    assert np.max(np.abs(z - ref)) < 1e-5
    assert np.max(np.abs(rt.encode(x[3]) - ref[3])) < 1e-5  # single window
    assert parity_error(vae, d, x) < 1e-5


def test_decoder_parity_with_torch(exported):
    vae, d, _ = exported
    z = np.random.default_rng(0).normal(size=(5, 16)).astype(np.float32)
    with torch.no_grad():
        ref = DecoderGraph(vae)(torch.from_numpy(z)).numpy()
    out = DecoderRuntime(d).decode(z)
    assert out.shape == (5, 2 * W + 1, 36)
    assert np.max(np.abs(out - ref)) < 1e-5


def test_metadata_in_json_and_in_the_onnx_file(exported):
    _, d, meta = exported
    on_disk = json.load(open(os.path.join(d, "metadata.json")))
    assert on_disk == meta
    assert meta["joint_names"] == list(ROBOT.upper_joint_names) and meta["robot"] == ROBOT.name
    assert (meta["window_half"], meta["window_frames"], meta["latent_dim"]) == (W, 2 * W + 1, 16)
    assert meta["control_period"] == 0.02 and meta["training_command"] == "top train vae --test"
    assert len(meta["normalization"]["mean"]) == 39 and meta["normalization"]["folded_into_graph"]
    from top_policies.model_metadata import sha256_file

    assert meta["sha256"] == sha256_file(os.path.join(d, "encoder.onnx"))
    props = EncoderRuntime(d).session.get_modelmeta().custom_metadata_map
    assert json.loads(props["joint_names"]) == meta["joint_names"]
    assert json.loads(props["window_half"]) == W and json.loads(props["control_period"]) == 0.02
    assert "sha256" not in props  # a file cannot carry its own hash


def test_encode_rejects_bad_windows(exported):
    rt = EncoderRuntime(exported[1])
    with pytest.raises(InvalidInputError, match="shape"):
        rt.encode(np.zeros((2 * W, 39)))
    bad = windows()[0]
    bad[0, 10] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        rt.encode(bad)


def test_refuses_a_tampered_file(exported, tmp_path):
    d = copy_model(exported[1], tmp_path)
    with open(os.path.join(d, "encoder.onnx"), "ab") as f:
        f.write(b"\0")
    with pytest.raises(ModelFileError, match=r"encoder\.onnx: sha256 .* does not match"):
        EncoderRuntime(d)


def test_refuses_a_tampered_hash(exported, tmp_path):
    d = copy_model(exported[1], tmp_path)
    edit_metadata(d, sha256="0" * 64)
    with pytest.raises(ModelFileError, match="0000000000"):
        EncoderRuntime(d)


def test_refuses_a_different_joint_order(exported, tmp_path):
    d = copy_model(exported[1], tmp_path)
    names = list(ROBOT.upper_joint_names)
    names[1], names[8] = names[8], names[1]
    edit_metadata(d, joint_names=names)
    with pytest.raises(ModelMetadataError, match=f"joint order differs .* index 1: model has '{names[1]}'"):
        EncoderRuntime(d)


def test_refuses_other_mismatches(exported, tmp_path):
    d = copy_model(exported[1], tmp_path)
    with pytest.raises(ModelMetadataError, match="control_period 0.02 s does not match the expected 0.01 s"):
        EncoderRuntime(d, control_period=0.01)
    edit_metadata(d, robot="unitree_h1")
    with pytest.raises(ModelMetadataError, match="robot 'unitree_h1'"):
        EncoderRuntime(d)
    edit_metadata(d, robot=ROBOT.name, window_half=W + 1)  # metadata.json no longer agrees with the file
    with pytest.raises(ModelMetadataError, match=r"metadata_props\['window_half'\]"):
        EncoderRuntime(d)
    os.remove(os.path.join(d, "metadata.json"))
    with pytest.raises(ModelFileError, match="metadata.json does not exist"):
        EncoderRuntime(d)


def test_runtime_does_not_import_torch(exported):
    code = (
        "import sys, numpy as np\n"
        "from top_policies.vae.runtime import EncoderRuntime\n"
        f"rt = EncoderRuntime({exported[1]!r})\n"
        f"z = rt.encode(np.tile(np.r_[np.zeros(3), 1, 0, 0, 0, 1, 0, np.zeros(30)], ({2 * W + 1}, 1)))\n"
        "assert z.shape == (16,)\n"
        "assert 'torch' not in sys.modules, 'runtime imported torch'\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
