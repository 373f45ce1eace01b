"""The graph parameters of a controller read the lower-body policy's and TOP's metadata through
the verified load: the time optimizer reads z when either takes it."""

import json
import os
import shutil

import pytest

from top_bringup.controllers import node_parameters
from top_core.errors import ModelIntegrityError, ModelMetadataError
from top_policies.evaluation.runner import ControllerSpec

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def spec(lower_dir: str, mode: str = "fixed", top: str = "top") -> ControllerSpec:
    return ControllerSpec(mode, mode, lower_dir=lower_dir, top_dir=os.path.join(ROOT, "models", top))


def test_use_latent_follows_the_committed_lower_policies():
    assert node_parameters(spec(os.path.join(ROOT, "models", "lower_body")))["time_optimizer"]["use_latent"] is True
    assert (
        node_parameters(spec(os.path.join(ROOT, "models", "lower_body_no_prior")))["time_optimizer"]["use_latent"]
        is False
    )


def test_use_latent_follows_the_committed_top_policies():
    no_z_lower = os.path.join(ROOT, "models", "lower_body_no_prior")
    # a TOP that takes z gets /reference/clip even when the legs do not read z ...
    assert node_parameters(spec(no_z_lower, "top"))["time_optimizer"]["use_latent"] is True
    # ... and one without z (the w/o motion prior ablation) does not
    assert node_parameters(spec(no_z_lower, "top", "top_no_prior"))["time_optimizer"]["use_latent"] is False


def test_a_tampered_lower_policy_is_refused(tmp_path):
    d = tmp_path / "lower"
    shutil.copytree(
        os.path.join(ROOT, "models", "lower_body_no_prior"),
        d,
        ignore=shutil.ignore_patterns("*.pt", "*.png", "*.log", "*.csv"),
    )
    meta = json.loads((d / "policy.json").read_text())
    (d / "policy.json").write_text(json.dumps(meta | {"kind": "top_policy"}))
    with pytest.raises(ModelMetadataError, match="policy.json: metadata 'kind' is 'top_policy'"):
        node_parameters(spec(str(d)))
    (d / "policy.json").write_text(json.dumps(meta))
    (d / "policy.onnx").write_bytes((d / "policy.onnx").read_bytes() + b"x")
    with pytest.raises(ModelIntegrityError, match="policy.onnx: sha256 .* does not match"):
        node_parameters(spec(str(d)))


def test_the_controllers_encoder_replaces_the_graph_files(monkeypatch):
    """A controller whose TOP takes z runs its own encoder: the controller's parameters replace
    the graph file's (pipeline.yaml names models/vae)."""
    import top_bringup.controllers as controllers
    from top_bringup.graph import load_graph

    spec = ControllerSpec("top", "top", top_dir=os.path.join(ROOT, "models", "top"), encoder_dir="/elsewhere/vae_x")
    params = node_parameters(spec)
    assert params["motion_encoder"] == {"model_dir": "/elsewhere/vae_x"}
    monkeypatch.setattr(controllers, "node_parameters", lambda _spec: params)
    graph = load_graph("pipeline", controller="top")
    nodes = {n.name: n for n in graph.nodes}
    assert nodes["motion_encoder"].parameters["model_dir"] == "/elsewhere/vae_x"
    assert nodes["time_optimizer"].parameters["mode"] == "top"
    # without z anywhere, the encoder keeps the file's folder
    fixed = node_parameters(
        ControllerSpec("fixed", "fixed", lower_dir=os.path.join(ROOT, "models", "lower_body_no_prior"))
    )
    assert "motion_encoder" not in fixed
