"""motion_encoder: /reference/motion (MotionFrame) -> /reference/clip (MotionClip with the latent z).

For every accepted frame the node publishes one MotionClip, in frame order, carrying the frame
and z = E(M_t), the mean of the motion prior's posterior for the window m_(t-W) .. m_(t+W)
sampled at the control period (0.02 s) around the frame's source_time. Windows are kept per
clip: a frame with frame_index 0 or a new source_id starts a new clip (a clip cut short, with no
last_frame, is flushed first).

Latency trade-off (``live_pad_future``):

- false (default, datasets and bag playback): a frame is published once its future half-window
  has arrived, i.e. W control periods later on the source clock (0.6 s for W = 30 at real time),
  or at clip end (last_frame), where the missing future repeats the last frame exactly as in
  training. z is what the model was trained on; the consumer must look W periods ahead, which
  a player of recorded motion can do.
- true (teleop): each frame is published on arrival with the future half padded with the newest
  frame (the frame itself), ``future_padded = true``. No latency is added, but such windows
  describe a motion that freezes at the present: z is biased toward "slowing down" during fast
  moves, and downstream policies see a motion prior they were not trained on. Use only when the
  future is unknowable.

Bad frames (NaN/inf, wrong lengths, unknown or missing joint names, degenerate orientation, out of
order) are rejected and counted on ~/status; the node keeps running. It refuses to start when the
model's metadata does not match the robot module (joint names and order, control period) or the
encoder file's hash does not match its metadata.

Latency is measured per published frame: *latency* from the frame's arrival to its MotionClip
publication (includes the wait for the future half-window), and *encode* (onnxruntime + publish).
Mean and p99 over the last 2000 frames are in the ~/status state string and logged every 10 s.
"""

from __future__ import annotations

import os
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType

from top_core.errors import InvalidInputError
from top_core.robots import get_robot
from top_msgs.msg import MotionClip, MotionFrame
from top_policies.vae.features import build_frames
from top_policies.vae.runtime import EncoderRuntime
from top_policies.vae.stream import ReadyWindow, StreamFrame, WindowAssembler
from top_ros import qos
from top_ros.conversions import named_joint_array
from top_ros.node import TopNode, run
from top_ros.params import declare, param

MOTION_TOPIC = "/reference/motion"
CLIP_TOPIC = "/reference/clip"
LATENCY_SAMPLES = 2000
LOG_PERIOD = 10.0  # s between latency summaries in the log


@dataclass(frozen=True)
class MotionEncoderParams:
    model_dir: str = param(
        "models/vae",
        "folder with encoder.onnx and metadata.json (relative: to the working directory, else to the repository root)",
    )
    robot: str = param("unitree_g1", "robot description the model must match")
    control_period: float = param(0.02, "control period (s) the model must have been trained at", 0.001, 1.0)
    live_pad_future: bool = param(
        False,
        "publish on arrival, future half-window padded with the newest frame "
        "(teleop: no added latency, windows unlike training)",
    )
    status_period: float = param(1.0, "s between ~/status updates", 0.1, 60.0)


def resolve_model_dir(path: str) -> str:
    if os.path.isabs(path) or os.path.isdir(path):
        return path
    repo = Path(__file__).resolve().parents[4]  # ros_ws/src/top_policies/top_policies/<this file>
    candidate = repo / path
    return str(candidate) if candidate.is_dir() else path


def frame_features(msg: MotionFrame, joint_names: tuple[str, ...]) -> np.ndarray:
    """Validated (D,) raw frame of a message; raises InvalidInputError with ``args[1]`` = reason."""
    n = len(msg.joint_names)
    if len(msg.position) != n or len(msg.velocity) != n:
        raise InvalidInputError(
            f"{n} joint names, {len(msg.position)} positions, {len(msg.velocity)} velocities", "length_mismatch"
        )
    unknown = [x for x in msg.joint_names if x not in joint_names]
    if unknown:
        raise InvalidInputError(f"unknown joint name(s) {unknown}; expected {list(joint_names)}", "unknown_joint")
    if len(set(msg.joint_names)) != n or n != len(joint_names):
        missing = [x for x in joint_names if x not in msg.joint_names]
        raise InvalidInputError(f"missing joint(s) {missing} or duplicate names", "missing_joint")
    values = np.concatenate(
        [
            np.asarray(msg.position, float),
            np.asarray(msg.velocity, float),
            np.asarray(msg.base_orientation_6d, float),
            np.asarray(msg.root_position, float),
            [msg.source_time],
        ]
    )
    if not np.all(np.isfinite(values)):
        raise InvalidInputError("position, velocity, orientation, root or source_time is NaN or infinite", "non_finite")
    o = np.asarray(msg.base_orientation_6d, float)
    a1, a2 = o[:3], o[3:]
    if not (np.linalg.norm(a1) > 1e-6 and np.linalg.norm(np.cross(a1, a2)) > 1e-6 * np.linalg.norm(a2)):
        raise InvalidInputError(f"base_orientation_6d {o.tolist()} has a zero or parallel column", "bad_orientation")
    q = named_joint_array("position", msg.joint_names, msg.position, joint_names)
    dq = named_joint_array("velocity", msg.joint_names, msg.velocity, joint_names)
    return build_frames(q[None], dq[None], np.asarray(msg.root_position, float), o)[0]


def _stats_ms(samples: deque) -> tuple[float, float]:
    if not samples:
        return float("nan"), float("nan")
    a = np.fromiter(samples, float) * 1e3
    return float(a.mean()), float(np.percentile(a, 99))


class MotionEncoder(TopNode):
    def __init__(self, **kwargs):
        super().__init__("motion_encoder", **kwargs)
        p = self.params = declare(self, MotionEncoderParams)
        self.robot = get_robot(p.robot)
        self.joint_names = tuple(self.robot.upper_joint_names)
        model_dir = resolve_model_dir(p.model_dir)
        # Refuses to start (ModelMetadataError / ModelFileError) on any mismatch with the robot.
        self.encoder = EncoderRuntime(model_dir, self.robot, p.control_period)
        self.assembler = WindowAssembler(self.encoder.window_half, self.encoder.control_period, p.live_pad_future)
        self.published = 0
        self.latency: deque[float] = deque(maxlen=LATENCY_SAMPLES)
        self.encode_time: deque[float] = deque(maxlen=LATENCY_SAMPLES)
        self._last_summary = time.monotonic()
        self._logged_published = 0

        self.pub = self.create_publisher(MotionClip, CLIP_TOPIC, qos.REFERENCE)
        self.create_subscription(MotionFrame, MOTION_TOPIC, self.on_frame, qos.REFERENCE)
        self.create_timer(p.status_period, self.on_status_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"encoder {self.encoder.id} from {model_dir}: W={self.encoder.window_half}, latent "
            f"{self.encoder.latent_dim}, live_pad_future={p.live_pad_future}"
        )
        self.set_state(self.state_text(), ready=True)

    # ------------------------------------------------------------ input
    def on_frame(self, msg: MotionFrame) -> None:
        received = time.monotonic()
        try:
            features = frame_features(msg, self.joint_names)
            frame = StreamFrame(
                msg.source_id,
                int(msg.frame_index),
                float(msg.source_time),
                bool(msg.last_frame),
                features,
                msg,
                received,
            )
            self.assembler.check(frame)
        except InvalidInputError as e:
            reason = e.args[1] if len(e.args) > 1 else "invalid"
            self.reject(MOTION_TOPIC, reason, f"{msg.source_id!r} frame {msg.frame_index}: {e.args[0]}")
            return
        self.accept()
        try:
            ready = self.assembler.push(frame)
            if ready:
                self.publish_windows(ready)
        except Exception as e:  # never let the executor die on one frame
            self.reject(MOTION_TOPIC, "internal_error", f"{type(e).__name__}: {e}")

    # ------------------------------------------------------------ output
    def publish_windows(self, ready: list[ReadyWindow]) -> None:
        t0 = time.monotonic()
        z = self.encoder.encode(np.stack([r.window for r in ready]))
        per_frame = (time.monotonic() - t0) / len(ready)
        for r, zi in zip(ready, z, strict=True):
            t1 = time.monotonic()
            out = MotionClip()
            out.frame = r.frame.payload
            out.z = zi.astype(np.float32).tolist()
            out.encoder_id = self.encoder.id
            out.window_half = self.encoder.window_half
            out.future_padded = bool(r.future_padded)
            self.pub.publish(out)
            now = time.monotonic()
            self.published += 1
            self.latency.append(now - r.frame.received)
            self.encode_time.append(per_frame + now - t1)
            self.get_logger().debug(
                f"{r.frame.source_id} frame {r.frame.frame_index}: latency {(now - r.frame.received) * 1e3:.2f} ms"
            )

    def state_text(self) -> str:
        lm, lp = _stats_ms(self.latency)
        em, ep = _stats_ms(self.encode_time)
        mode = "live" if self.params.live_pad_future else "offline"
        return (
            f"running ({mode}, W={self.encoder.window_half}): published {self.published}, pending "
            f"{self.assembler.pending}; latency mean {lm:.2f} ms p99 {lp:.2f} ms; encode mean {em:.3f} ms "
            f"p99 {ep:.3f} ms"
        )

    def on_status_timer(self) -> None:
        self.state = self.state_text()
        self.publish_status()  # also when only the rejection counters changed
        now = time.monotonic()
        if now - self._last_summary >= LOG_PERIOD and self.published > self._logged_published:
            self.get_logger().info(self.state_text())
            self._last_summary, self._logged_published = now, self.published


def main(args=None) -> None:
    raise SystemExit(run(MotionEncoder, args))


if __name__ == "__main__":
    main()
