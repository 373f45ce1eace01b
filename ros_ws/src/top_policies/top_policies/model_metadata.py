"""Model metadata: the JSON file beside every exported model, written once and verified on every load.

Two layouts, one scheme:

- a policy ``policy.onnx`` has ``policy.json`` beside it (``<stem>.json``), holding ``onnx_file``
  and the file's ``sha256`` (:func:`write_metadata`, :func:`load_policy_metadata`);
- the motion prior's ``encoder.onnx`` and ``decoder.onnx`` share one ``metadata.json`` that holds
  both hashes (keys ``sha256`` and ``decoder_sha256``, see ``vae/export.py``).

Every reader goes through :func:`load_verified`: the model file exists, its metadata file reads as
a JSON object with the required keys and format, the model file hashes to the metadata's value,
and every value this robot/node needs is there. A runtime that opened an onnxruntime session then
checks the file's own ``metadata_props`` against the JSON (:func:`check_session_props`).

Errors name the file and the problem:

- ModelFileError: a model or metadata file does not exist;
- ModelMetadataError: a required key is missing, the format is unknown, a value is not the one
  this robot/node needs, or the file's metadata_props disagree with the JSON;
- ModelIntegrityError, both of the above: the metadata file is not a JSON object, or the model
  file does not hash to its metadata (changed or replaced after export).

NOTE: a file cannot carry its own hash (writing the hash changes the file), so hashes live in
the JSON only and metadata_props carry everything else.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from typing import Any, Literal

from top_core.errors import ModelFileError, ModelIntegrityError, ModelMetadataError

POLICY_FILE = "policy.onnx"
# Keys every exported policy carries (both kinds); a runtime adds the ones only its kind has.
POLICY_REQUIRED = ("kind", "robot", "onnx_file", "sha256", "control_period", "obs_dim", "latent_dim", "use_latent")

# How a model file stores a metadata value in its metadata_props (strings only):
# "json" - json.dumps(value, sort_keys=True) (the motion prior), "str" - str(value) (the policies).
PropsEncoding = Literal["json", "str"]


def z_encoder_mismatch(got: str, want: str, model: str, encoder: str) -> str:
    """Why ``model``, trained on z of encoder ``want`` (the folder ``encoder``), refuses a z from
    encoder ``got``; "" when they agree or either id is unknown."""
    if not got or not want or got == want:
        return ""
    return (
        f"z from encoder {got}, {model} was trained on encoder {want} ({encoder or 'unnamed'}): run that motion encoder"
    )


def sha256_file(path: str) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_json(path: str, data: Mapping, *, indent: int | None = 2, final_newline: bool = False) -> None:
    """Write ``data`` as JSON to ``path`` atomically (a temporary file, then ``os.replace``), so a
    reader never sees half a file. The text is ``json.dumps(data, indent=indent)``, plus a newline
    when ``final_newline``."""
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(json.dumps(data, indent=indent) + ("\n" if final_newline else ""))
    os.replace(tmp, path)


def metadata_path(model_path: str) -> str:
    """The metadata file of a single-file model: ``<stem>.json`` beside it."""
    return os.path.splitext(model_path)[0] + ".json"


def read_metadata(path: str, *, required: Iterable[str] = (), format: str | None = None) -> dict:
    """The metadata object in ``path``, with every ``required`` key and, when given, ``"format"``
    equal to ``format``. Not verified against a model file: readers use :func:`load_verified`."""
    try:
        with open(path, encoding="utf-8") as f:
            meta = json.load(f)
    except FileNotFoundError:
        raise ModelFileError(f"model metadata {path} does not exist (every exported model carries one)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelIntegrityError(f"model metadata {path} is not readable JSON: {e}") from None
    if not isinstance(meta, dict):
        raise ModelIntegrityError(f"model metadata {path} holds a JSON {type(meta).__name__}, not an object")
    required = list(required)
    missing = [k for k in required if k not in meta]
    if missing:
        raise ModelMetadataError(f"model metadata {path}: missing key(s) {missing}; required: {required}")
    if format is not None and meta.get("format") != format:
        raise ModelMetadataError(f"model metadata {path}: format {meta.get('format')!r} is not {format!r}")
    return meta


def verify_hash(model_path: str, meta: Mapping, meta_path: str, key: str = "sha256") -> str:
    """Check that ``model_path`` hashes to ``meta[key]``; return the digest."""
    if not os.path.isfile(model_path):
        raise ModelFileError(f"model file {model_path} does not exist")
    if key not in meta:
        raise ModelMetadataError(f"model metadata {meta_path}: missing key {key!r} (the sha256 of {model_path})")
    digest = sha256_file(model_path)
    if digest != meta[key]:
        raise ModelIntegrityError(
            f"{model_path}: sha256 {digest} does not match {meta_path} ({key}: {meta[key]}); "
            "the file was changed or replaced after export"
        )
    return digest


def check_expected(meta: Mapping, expected: Mapping, meta_path: str) -> None:
    """Check that every key of ``expected`` has that value in ``meta`` (tuples compare as lists,
    since JSON has no tuples)."""
    for key, want in expected.items():
        if isinstance(want, tuple):
            want = list(want)
        if key not in meta:
            raise ModelMetadataError(f"{meta_path}: metadata has no {key!r}; this robot/node needs {want!r}")
        if meta[key] != want:
            raise ModelMetadataError(f"{meta_path}: metadata {key!r} is {meta[key]!r}, this robot/node needs {want!r}")


def prop_value(value: Any, encoding: PropsEncoding) -> str:
    """``value`` as a model file's metadata_props stores it."""
    return json.dumps(value, sort_keys=True) if encoding == "json" else str(value)


def check_session_props(
    session,
    meta: Mapping,
    model_path: str,
    meta_path: str | None = None,
    *,
    required: Iterable[str] = (),
    encoding: PropsEncoding = "json",
) -> None:
    """Check that the metadata_props of an onnxruntime session on ``model_path`` agree with its
    metadata JSON ``meta`` read from ``meta_path`` (default ``<stem>.json``; keys the JSON lacks are
    not compared) and hold every ``required`` key. JSON-encoded values compare as decoded values,
    str-encoded ones as text."""
    meta_path = meta_path or metadata_path(model_path)
    props = session.get_modelmeta().custom_metadata_map
    for key, value in props.items():
        if key not in meta:
            continue
        if encoding == "json":
            try:
                agrees = json.loads(value) == meta[key]
            except json.JSONDecodeError:
                raise ModelMetadataError(f"{model_path}: metadata_props[{key!r}] = {value[:80]} is not JSON") from None
        else:
            agrees = value == str(meta[key])
        if not agrees:
            raise ModelMetadataError(
                f"{model_path}: metadata_props[{key!r}] = {value[:80]} disagrees with "
                f"{meta_path} ({prop_value(meta[key], encoding)[:80]})"
            )
    for key in required:
        if key not in props:
            raise ModelMetadataError(f"{model_path}: metadata_props lacks {key!r}")


def load_verified(
    model_path: str,
    expected: Mapping | None = None,
    *,
    meta_path: str | None = None,
    hash_key: str = "sha256",
    required: Iterable[str] = (),
    format: str | None = None,
) -> dict:
    """The metadata of ``model_path`` (default file: ``<stem>.json``), verified: the model file
    exists and hashes to ``meta[hash_key]``, the metadata has every ``required`` key and the
    ``format``, and every key of ``expected`` has the value this robot/node needs."""
    meta_path = meta_path or metadata_path(model_path)
    if not os.path.isfile(model_path):
        raise ModelFileError(f"model file {model_path} does not exist")
    meta = read_metadata(meta_path, required=(*required, hash_key), format=format)
    verify_hash(model_path, meta, meta_path, hash_key)
    check_expected(meta, expected or {}, meta_path)
    return meta


def write_metadata(onnx_path: str, meta: Mapping) -> dict:
    """Add the file name and hash to ``meta`` and write it beside the ONNX file as ``<stem>.json``
    (``policy.json`` for ``policy.onnx``); return what was written."""
    meta = dict(meta)
    meta["onnx_file"] = os.path.basename(onnx_path)
    meta["sha256"] = sha256_file(onnx_path)
    write_json(metadata_path(onnx_path), meta, indent=2)
    return meta


def load_policy_metadata(policy_dir: str, expected: Mapping | None = None, *, required: Iterable[str] = ()) -> dict:
    """The verified ``policy.json`` of the policy in ``policy_dir`` (:func:`load_verified` with the
    keys every policy carries, plus ``required``)."""
    return load_verified(os.path.join(policy_dir, POLICY_FILE), expected, required=(*POLICY_REQUIRED, *required))
