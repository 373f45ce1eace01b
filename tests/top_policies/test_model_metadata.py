"""The shared model-metadata scheme: atomic writes, verified reads, and an error per failure mode
that names the file and the problem."""

import glob
import json
import os
import re
from types import SimpleNamespace

import pytest

from top_core.errors import ModelFileError, ModelMetadataError
from top_policies.model_metadata import (
    POLICY_FILE,
    POLICY_REQUIRED,
    ModelIntegrityError,
    check_expected,
    check_session_props,
    load_policy_metadata,
    load_verified,
    metadata_path,
    prop_value,
    read_metadata,
    sha256_file,
    verify_hash,
    write_json,
    write_metadata,
)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
POLICY_META = {
    "kind": "lower_body_policy",
    "robot": "unitree_g1",
    "control_period": 0.02,
    "obs_dim": 3,
    "latent_dim": 0,
    "use_latent": False,
    "joint_names": ["a", "b"],
}


def named(path: str, problem: str) -> str:
    """A pattern for an error message that names ``path`` and then ``problem``."""
    return re.escape(str(path)) + ".*" + problem


@pytest.fixture
def policy_dir(tmp_path):
    (tmp_path / POLICY_FILE).write_bytes(b"not really onnx, but bytes to hash")
    write_metadata(str(tmp_path / POLICY_FILE), POLICY_META)
    return tmp_path


def session_with(props: dict):
    """A stand-in for an onnxruntime session: only its metadata_props are read."""
    return SimpleNamespace(get_modelmeta=lambda: SimpleNamespace(custom_metadata_map=props))


def test_sha256_file_is_the_hex_digest_of_the_bytes(tmp_path):
    p = tmp_path / "f.bin"
    p.write_bytes(b"abc")
    assert sha256_file(str(p)) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


def test_write_json_is_atomic_and_formats_as_asked(tmp_path):
    p = tmp_path / "m.json"
    p.write_text("old")
    write_json(str(p), {"a": [1, 2]}, indent=1, final_newline=True)
    assert p.read_text() == '{\n "a": [\n  1,\n  2\n ]\n}\n'
    write_json(str(p), {"a": 1})
    assert p.read_text() == '{\n  "a": 1\n}'
    assert os.listdir(tmp_path) == ["m.json"]  # no temporary file left behind


def test_write_metadata_adds_the_file_name_and_hash_beside_the_onnx_file(policy_dir):
    path = policy_dir / POLICY_FILE
    meta = json.loads((policy_dir / "policy.json").read_text())
    assert metadata_path(str(path)) == str(policy_dir / "policy.json")
    assert meta == {**POLICY_META, "onnx_file": POLICY_FILE, "sha256": sha256_file(str(path))}
    assert load_verified(str(path), {"robot": "unitree_g1"}) == meta
    assert load_policy_metadata(str(policy_dir), {"kind": "lower_body_policy"}) == meta


def test_read_metadata_names_the_file_and_the_problem(tmp_path):
    p = tmp_path / "metadata.json"
    with pytest.raises(ModelFileError, match=named(p, "does not exist")):
        read_metadata(str(p))
    p.write_text("{not json")
    with pytest.raises(ModelIntegrityError, match=named(p, "not readable JSON")):
        read_metadata(str(p))
    p.write_text("[1, 2]")
    with pytest.raises(ModelIntegrityError, match=named(p, "JSON list, not an object")):
        read_metadata(str(p))
    p.write_text(json.dumps({"format": "top_motion_prior/0", "robot": "g1"}))
    with pytest.raises(ModelMetadataError, match=named(p, r"missing key\(s\) \['sha256'\]")):
        read_metadata(str(p), required=("robot", "sha256"))
    with pytest.raises(ModelMetadataError, match=named(p, "format 'top_motion_prior/0' is not 'top_motion_prior/1'")):
        read_metadata(str(p), format="top_motion_prior/1")
    assert read_metadata(str(p), required=("robot",), format="top_motion_prior/0")["robot"] == "g1"


def test_an_integrity_error_is_both_a_file_and_a_metadata_error():
    assert issubclass(ModelIntegrityError, ModelFileError) and issubclass(ModelIntegrityError, ModelMetadataError)


def test_verify_hash_names_the_model_file_the_metadata_file_and_both_hashes(policy_dir):
    path, meta_path = policy_dir / POLICY_FILE, policy_dir / "policy.json"
    meta = json.loads(meta_path.read_text())
    assert verify_hash(str(path), meta, str(meta_path)) == meta["sha256"]
    with pytest.raises(ModelMetadataError, match=named(meta_path, "missing key 'decoder_sha256'")):
        verify_hash(str(path), meta, str(meta_path), key="decoder_sha256")
    path.write_bytes(path.read_bytes() + b"x")
    digest = sha256_file(str(path))
    with pytest.raises(
        ModelIntegrityError,
        match=named(path, f"sha256 {digest} does not match {re.escape(str(meta_path))} \\(sha256: {meta['sha256']}\\)"),
    ):
        verify_hash(str(path), meta, str(meta_path))
    with pytest.raises(ModelFileError, match=named(policy_dir / "gone.onnx", "does not exist")):
        verify_hash(str(policy_dir / "gone.onnx"), meta, str(meta_path))


def test_check_expected_names_the_file_the_key_and_both_values():
    meta = {"robot": "unitree_h1", "joint_names": ["a", "b"]}
    check_expected(meta, {"joint_names": ("a", "b")}, "m.json")  # a tuple matches its JSON list
    with pytest.raises(
        ModelMetadataError, match="m.json: metadata 'robot' is 'unitree_h1', this robot/node needs 'unitree_g1'"
    ):
        check_expected(meta, {"robot": "unitree_g1"}, "m.json")
    with pytest.raises(ModelMetadataError, match="m.json: metadata has no 'horizon'; this robot/node needs 10"):
        check_expected(meta, {"horizon": 10}, "m.json")


def test_load_verified_refuses_each_broken_piece(policy_dir, tmp_path):
    path, meta_path = policy_dir / POLICY_FILE, policy_dir / "policy.json"
    with pytest.raises(ModelMetadataError, match=named(meta_path, "'robot' is 'unitree_g1'.*needs 'unitree_h1'")):
        load_verified(str(path), {"robot": "unitree_h1"})
    with pytest.raises(ModelMetadataError, match=named(meta_path, r"missing key\(s\) \['horizon'\]")):
        load_policy_metadata(str(policy_dir), required=("horizon",))
    meta = json.loads(meta_path.read_text())
    del meta["use_latent"]
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(ModelMetadataError, match=named(meta_path, r"missing key\(s\) \['use_latent'\]")):
        load_policy_metadata(str(policy_dir))
    meta_path.unlink()
    with pytest.raises(ModelFileError, match=named(meta_path, "does not exist")):
        load_verified(str(path))
    with pytest.raises(ModelFileError, match=named(tmp_path / "none" / POLICY_FILE, "does not exist")):
        load_policy_metadata(str(tmp_path / "none"))


def test_session_props_agree_with_the_json_or_name_the_key():
    meta = {"window_half": 4, "joint_names": ["a", "b"], "robot": "g1"}
    as_json = {k: prop_value(v, "json") for k, v in meta.items()} | {"extra": "1"}  # keys the JSON lacks: ignored
    check_session_props(session_with(as_json), meta, "enc.onnx", "metadata.json", required=("window_half",))
    with pytest.raises(
        ModelMetadataError,
        match=r"enc.onnx: metadata_props\['window_half'\] = 5 disagrees with "
        r"metadata.json \(4\)",
    ):
        check_session_props(session_with(as_json | {"window_half": "5"}), meta, "enc.onnx", "metadata.json")
    with pytest.raises(ModelMetadataError, match=r"enc.onnx: metadata_props\['robot'\] = g1 is not JSON"):
        check_session_props(session_with(as_json | {"robot": "g1"}), meta, "enc.onnx", "metadata.json")
    with pytest.raises(ModelMetadataError, match="enc.onnx: metadata_props lacks 'latent_dim'"):
        check_session_props(session_with(as_json), meta, "enc.onnx", "metadata.json", required=("latent_dim",))


def test_str_encoded_session_props_compare_as_text():
    meta = {"kind": "top_policy", "horizon": 10, "control_period": 0.02}
    props = {k: prop_value(v, "str") for k, v in meta.items()}
    assert props == {"kind": "top_policy", "horizon": "10", "control_period": "0.02"}
    check_session_props(session_with(props), meta, "m/policy.onnx", encoding="str")
    with pytest.raises(
        ModelMetadataError,
        match=r"m/policy.onnx: metadata_props\['horizon'\] = 1 disagrees with "
        r"m/policy.json \(10\)",
    ):
        check_session_props(session_with(props | {"horizon": "1"}), meta, "m/policy.onnx", encoding="str")


def test_the_committed_models_verify_and_their_metadata_files_are_written_byte_for_byte(tmp_path):
    """Every committed model loads through the shared scheme, and the writers' format reproduces
    the committed files exactly (policy.json: indent 2; metadata.json: indent 1 and a newline)."""
    dirs = sorted(os.path.dirname(p) for p in glob.glob(os.path.join(ROOT, "models", "*", "policy.json")))
    assert dirs, "no committed policies found"
    for d in dirs:
        meta = load_policy_metadata(d)
        assert set(POLICY_REQUIRED) <= set(meta)
        write_json(str(tmp_path / "policy.json"), meta, indent=2)
        assert (tmp_path / "policy.json").read_bytes() == open(os.path.join(d, "policy.json"), "rb").read(), d
    vaes = sorted(os.path.dirname(p) for p in glob.glob(os.path.join(ROOT, "models", "*", "metadata.json")))
    assert os.path.join(ROOT, "models", "vae") in vaes
    for vae in vaes:
        meta_path = os.path.join(vae, "metadata.json")
        for name, key in (("encoder.onnx", "sha256"), ("decoder.onnx", "decoder_sha256")):
            fmt = "top_motion_prior/1"
            meta = load_verified(os.path.join(vae, name), meta_path=meta_path, hash_key=key, format=fmt)
        write_json(str(tmp_path / "metadata.json"), meta, indent=1, final_newline=True)
        assert (tmp_path / "metadata.json").read_bytes() == open(meta_path, "rb").read(), vae


def test_every_committed_model_comes_with_its_command_config_log_and_curves():
    """A trained model folder (a policy.json or a VAE's metadata.json) holds the command that
    trained it, its resolved config, its training log and its curves; the command file ends with
    the command itself (a `top train` or `python -m top_policies` line)."""
    found = glob.glob(os.path.join(ROOT, "models", "*", "policy.json"))
    found += glob.glob(os.path.join(ROOT, "models", "*", "metadata.json"))
    dirs = sorted({os.path.dirname(p) for p in found})
    assert len(dirs) >= 3
    for d in dirs:
        missing = [
            f
            for f in ("command.txt", "config.yaml", "train_log.csv", "curves.png")
            if not os.path.isfile(os.path.join(d, f))
        ]
        assert not missing, f"{d}: no {missing}"
        lines = [ln for ln in open(os.path.join(d, "command.txt"), encoding="utf-8").read().splitlines() if ln.strip()]
        commands = [ln for ln in lines if not ln.startswith("#")]
        assert commands and re.match(r"(top train |python -m top_policies\.)", commands[-1]), d
        with open(os.path.join(d, "train_log.csv"), encoding="utf-8") as f:
            assert sum(1 for _ in f) >= 2, f"{d}/train_log.csv: no logged row"
