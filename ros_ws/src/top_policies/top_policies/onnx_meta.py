"""Exported-policy metadata: written beside every ONNX file, verified by every runtime.

A node refuses to start when the metadata does not match the robot module or the file's hash.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping

from top_core.errors import ModelFileError, ModelMetadataError


def sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_metadata(onnx_path: str, meta: Mapping) -> dict:
    """Add the file hash and write the metadata beside the ONNX file, as ``<name>.json``
    (``policy.json`` for ``policy.onnx``; write, then rename)."""
    meta = dict(meta)
    meta["onnx_file"] = os.path.basename(onnx_path)
    meta["sha256"] = sha256_file(onnx_path)
    path = os.path.join(os.path.dirname(onnx_path), os.path.splitext(os.path.basename(onnx_path))[0] + ".json")
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(meta, f, indent=2)
    os.replace(tmp, path)
    return meta


def load_verified(onnx_path: str, expected: Mapping) -> dict:
    """Read the metadata beside ``onnx_path``, check the hash and every expected key.

    ``expected`` maps metadata keys to the values this robot/node needs; a mismatch raises
    ModelMetadataError naming the file, the key, the found and the expected value.
    """
    if not os.path.isfile(onnx_path):
        raise ModelFileError(f"model file {onnx_path} does not exist")
    meta_path = os.path.splitext(onnx_path)[0] + ".json"
    if not os.path.isfile(meta_path):
        raise ModelFileError(f"model metadata {meta_path} does not exist (every exported policy carries one)")
    try:
        with open(meta_path, encoding="utf-8") as f:
            meta = json.load(f)
    except json.JSONDecodeError as e:
        raise ModelFileError(f"model metadata {meta_path} is not valid JSON: {e}") from None
    digest = sha256_file(onnx_path)
    if meta.get("sha256") != digest:
        raise ModelMetadataError(
            f"{onnx_path}: sha256 {digest[:16]}... does not match its metadata ({str(meta.get('sha256'))[:16]}...): "
            "the file was changed after export"
        )
    for key, want in expected.items():
        got = meta.get(key)
        if isinstance(want, tuple):
            want = list(want)
        if got != want:
            raise ModelMetadataError(f"{onnx_path}: metadata {key!r} is {got!r}, this robot/node needs {want!r}")
    return meta
