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


def test_the_default_rule_takes_the_most_t_clips_within_the_m_bound_then_ties_times_by_tilt():
    from top_bringup.controllers import best_controller

    def a(success, time_cost, e_g=0.02):
        return {"success": success, "time_cost": time_cost, "e_g": e_g}

    m = {"slow_on_m": a(100.0, 17.0), "fast": a(100.0, 15.0), "steady": a(100.0, 15.2), "lean": a(100.0, 15.0)}
    m |= {"fixed_root": a(100.0, 15.0), "oracle_fixed": a(100.0, 15.0), "falls": a(100.0, 15.0)}
    t = {
        "slow_on_m": a(100.0, 10.0),  # the most T in the least time, but M beyond 16.5 s
        "fixed_root": a(100.0, 15.0),  # the pinned base is no controller
        "oracle_fixed": a(100.0, 20.0),  # nor is the oracle
        "falls": a(90.0, 20.0),
        "fast": a(100.0, 30.0, e_g=0.03),
        "steady": a(100.0, 30.2, e_g=0.01),  # within 1 % of the fastest: a tie, the lower tilt wins
        "lean": a(100.0, 31.0, e_g=0.001),  # 3 % slower: no tie
    }
    assert best_controller(t, m) == "steady"
    assert best_controller({**t, "steady": a(100.0, 30.4, e_g=0.01)}, m) == "fast"
    # a tie goes to the row that holds most of M with 3 kg a hand, whatever its tilt; a row not
    # measured under the payload ranks after every measured one
    assert best_controller(t, m, {"fast": a(100.0, 15.0), "steady": a(50.0, 15.0)}) == "fast"
    assert best_controller(t, m, {"fast": a(100.0, 15.0)}) == "fast"
    assert best_controller(t, m, {"lean": a(100.0, 15.0)}) == "steady"  # no tie: loads do not count
    with pytest.raises(ValueError, match="no row plays M within"):
        best_controller(t, {k: a(100.0, 20.0) for k in m})


def test_the_default_controller_is_the_rules_pick_of_the_committed_results():
    """DEFAULT_CONTROLLER follows docs/results/{T,M}/metrics.json and the 3 kg rows of set M in
    docs/results/robustness.json (`top report`) by the rule."""
    from top_bringup.controllers import DEFAULT_CONTROLLER, best_controller

    results = {}
    for s in ("T", "M"):
        with open(os.path.join(ROOT, "docs", "results", s, "metrics.json"), encoding="utf-8") as f:
            results[s] = json.load(f)["results"]
    with open(os.path.join(ROOT, "docs", "results", "robustness.json"), encoding="utf-8") as f:
        loaded = json.load(f)["M_payload3"]
    assert DEFAULT_CONTROLLER in loaded  # the default is measured under the payload
    assert best_controller(results["T"], results["M"], loaded) == DEFAULT_CONTROLLER


def test_the_stance_lean_reaches_the_lower_body_node_under_the_residual_only():
    from top_bringup.controllers import parse
    from top_core.errors import ConfigError

    lower = node_parameters(parse("residual+lean+speed_limit:2.0", str(ROOT)))["lower_body_policy"]
    assert lower["stance_lean"] is True and lower["controller"] == "policy"
    assert lower["model_dir"].endswith("models/lower_body_residual")
    assert node_parameters(parse("residual+speed_limit:2.0", str(ROOT)))["lower_body_policy"]["stance_lean"] is False
    with pytest.raises(ConfigError, match="stance lean runs in the graph under the residual policy only"):
        node_parameters(parse("stiff_stance+lean+fixed:0.01", str(ROOT)))
