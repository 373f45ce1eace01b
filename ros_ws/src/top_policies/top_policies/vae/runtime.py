"""Run the exported motion-prior encoder with onnxruntime only (no torch).

    rt = EncoderRuntime("models/vae")       # verifies metadata, robot and file hash
    z = rt.encode(window)                   # (2W+1, D) -> (latent,), or (N, 2W+1, D) -> (N, latent)

Checks at construction (the shared scheme of ``top_policies.model_metadata``), each failing with
the file and the mismatch named:

- encoder.onnx and metadata.json exist (ModelFileError);
- metadata.json is a JSON object with every required key and the known format (ModelMetadataError);
- encoder.onnx hashes to metadata.json's ``sha256`` (decoder.onnx: ``decoder_sha256``)
  (ModelIntegrityError, a ModelFileError);
- robot name, joint names *and order*, and control period match the robot module (ModelMetadataError);
- the file's metadata_props agree with metadata.json (ModelMetadataError);
- the graph's input/output shapes match window and latent size (ModelMetadataError).

NOTE: the robot description has no control period of its own yet; the expected period is
``robot.extra["control_period"]`` when present, else the stack's 0.02 s.
"""

from __future__ import annotations

import os

import numpy as np

from top_core.errors import InvalidInputError, ModelFileError, ModelMetadataError
from top_core.robots import RobotDescription, get_robot
from top_policies.model_metadata import check_session_props, load_verified
from top_policies.vae.features import CONTROL_PERIOD, FrameLayout

FORMAT = "top_motion_prior/1"
METADATA_FILE = "metadata.json"
REQUIRED = (
    "format",
    "robot",
    "joint_names",
    "window_half",
    "window_frames",
    "control_period",
    "latent_dim",
    "normalization",
    "training_command",
    "sha256",
)
# metadata_props every model file carries (JSON-encoded, one per key)
REQUIRED_PROPS = ("joint_names", "window_half", "latent_dim", "control_period")


def expected_control_period(robot: RobotDescription) -> float:
    return float(robot.extra.get("control_period", CONTROL_PERIOD))


def check_robot(meta: dict, robot: RobotDescription, control_period: float, where: str) -> None:
    if meta["robot"] != robot.name:
        raise ModelMetadataError(f"{where}: model is for robot {meta['robot']!r}, this robot is {robot.name!r}")
    names, want = list(meta["joint_names"]), list(robot.upper_joint_names)
    if names != want:
        if sorted(names) == sorted(want):
            first = next(i for i, (a, b) in enumerate(zip(names, want, strict=True)) if a != b)
            raise ModelMetadataError(
                f"{where}: joint order differs from robot {robot.name!r} at index {first}: model has "
                f"{names[first]!r}, robot has {want[first]!r}. Model order: {names}; robot order: {want}"
            )
        raise ModelMetadataError(
            f"{where}: joint names {names} do not match robot {robot.name!r} upper-body joints {want}"
        )
    if not abs(float(meta["control_period"]) - control_period) <= 1e-9:
        raise ModelMetadataError(
            f"{where}: control_period {meta['control_period']} s does not match the expected {control_period} s"
        )


class _OnnxModel:
    """Shared loading: verified metadata, robot checks, single-threaded session, metadata_props."""

    file_key = ""
    hash_key = ""

    def __init__(self, model_dir: str, robot: RobotDescription | None = None, control_period: float | None = None):
        import onnxruntime as ort

        self.model_dir = model_dir
        self.robot = robot or get_robot()
        meta_path = os.path.join(model_dir, METADATA_FILE)
        self.path = os.path.join(model_dir, self.file_key)
        self.meta = load_verified(
            self.path, meta_path=meta_path, hash_key=self.hash_key, required=REQUIRED, format=FORMAT
        )
        cp = expected_control_period(self.robot) if control_period is None else float(control_period)
        check_robot(self.meta, self.robot, cp, meta_path)
        self.layout = FrameLayout(len(self.robot.upper_joint_names))
        self.window_half = int(self.meta["window_half"])
        self.frames = int(self.meta["window_frames"])
        self.latent_dim = int(self.meta["latent_dim"])
        self.control_period = float(self.meta["control_period"])
        self.id = self.meta[self.hash_key][:16]

        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        try:
            self.session = ort.InferenceSession(self.path, sess_options=opts, providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime raises its own exception types
            raise ModelFileError(f"{self.path}: onnxruntime cannot load it: {e}") from None
        check_session_props(self.session, self.meta, self.path, meta_path, required=REQUIRED_PROPS, encoding="json")
        self.input_name = self.session.get_inputs()[0].name
        self.output_name = self.session.get_outputs()[0].name


class EncoderRuntime(_OnnxModel):
    """The encoder mean: raw windows (physical units, FrameLayout order) -> latent z."""

    file_key = "encoder.onnx"
    hash_key = "sha256"

    def __init__(self, model_dir: str, robot: RobotDescription | None = None, control_period: float | None = None):
        super().__init__(model_dir, robot, control_period)
        shape = self.session.get_inputs()[0].shape
        if list(shape[1:]) != [self.frames, self.layout.dim]:
            raise ModelMetadataError(
                f"{self.path}: input shape {shape} does not match window_frames="
                f"{self.frames} and frame size {self.layout.dim}"
            )

    def encode(self, window: np.ndarray) -> np.ndarray:
        """(2W+1, D) -> (latent,) or (N, 2W+1, D) -> (N, latent), float32."""
        x = np.asarray(window, dtype=np.float32)
        single = x.ndim == 2
        if single:
            x = x[None]
        if x.ndim != 3 or x.shape[1:] != (self.frames, self.layout.dim):
            raise InvalidInputError(
                f"window has shape {np.shape(window)}, expected ({self.frames}, "
                f"{self.layout.dim}) or (N, {self.frames}, {self.layout.dim})"
            )
        if not np.all(np.isfinite(x)):
            raise InvalidInputError("window contains NaN or infinite values")
        z = self.session.run([self.output_name], {self.input_name: x})[0]
        return z[0] if single else z


class DecoderRuntime(_OnnxModel):
    """The decoder: z -> raw frames (orientation 6D, q rad, dq rad/s)."""

    file_key = "decoder.onnx"
    hash_key = "decoder_sha256"

    def decode(self, z: np.ndarray) -> np.ndarray:
        """(latent,) -> (2W+1, O) or (N, latent) -> (N, 2W+1, O)."""
        x = np.asarray(z, dtype=np.float32)
        single = x.ndim == 1
        if single:
            x = x[None]
        if x.ndim != 2 or x.shape[1] != self.latent_dim:
            raise InvalidInputError(
                f"z has shape {np.shape(z)}, expected ({self.latent_dim},) or (N, {self.latent_dim})"
            )
        out = self.session.run([self.output_name], {self.input_name: x})[0]
        return out[0] if single else out
