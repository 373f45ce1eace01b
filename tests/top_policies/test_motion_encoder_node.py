"""motion_encoder in-process: one MotionClip per frame, in order, z as offline; bad frames rejected.

Each test runs on its own rclpy Context (the domain comes from tests/conftest.py, unique per run)
and waits on subscription matching and on received messages, never on sleeps.
"""

import json
import os
import shutil
import time

import numpy as np
import pytest
import rclpy
import torch
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from top_core.errors import ModelMetadataError
from top_core.robots import get_robot
from top_core.rotations import IDENTITY_6D
from top_msgs.msg import MotionClip, MotionFrame
from top_policies.motion_encoder_node import MotionEncoder
from top_policies.vae.config import ModelConfig, VaeConfig
from top_policies.vae.data import synthetic_clips
from top_policies.vae.export import export_model
from top_policies.vae.features import build_frames, clip_windows
from top_policies.vae.model import MotionVAE
from top_policies.vae.runtime import EncoderRuntime
from top_ros import qos

torch.set_num_threads(1)
ROBOT = get_robot()
NAMES = list(ROBOT.upper_joint_names)
W, LATENT = 4, 8
ROOT = [0.0, 0.0, 0.78]


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    torch.manual_seed(0)
    vae = MotionVAE(ModelConfig(window_half=W, latent_dim=LATENT, channels=(8, 8, 8, 8)))
    d = str(tmp_path_factory.mktemp("vae"))
    export_model(vae, VaeConfig(model=vae.cfg), ROBOT, d, command="test")
    return d


@pytest.fixture
def clip():
    c = synthetic_clips(NAMES, ROBOT.default_positions[ROBOT.upper_indices], 1, 14, seed=3)[0]
    return c["positions"], c["velocities"]


class Harness:
    def __init__(self, model_dir: str, **params):
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        overrides = [Parameter("model_dir", value=model_dir), Parameter("status_period", value=0.1)]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        self.node = MotionEncoder(context=self.ctx, parameter_overrides=overrides)
        self.probe = rclpy.create_node("probe", context=self.ctx)
        self.pub = self.probe.create_publisher(MotionFrame, "/reference/motion", qos.REFERENCE)
        self.clips: list[MotionClip] = []
        self.probe.create_subscription(MotionClip, "/reference/clip", self.clips.append, qos.REFERENCE)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        self.spin_until(
            lambda: self.pub.get_subscription_count() >= 1 and self.node.pub.get_subscription_count() >= 1, "discovery"
        )

    def spin_until(self, cond, what: str, timeout: float = 15.0) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()
        self.ctx.try_shutdown()


def frame_msg(q, dq, i, n, sid="M/wipe/test-0001", order=None, live=False) -> MotionFrame:
    order = order if order is not None else list(range(len(NAMES)))
    m = MotionFrame()
    m.header.frame_id = "pelvis"
    m.source_id, m.frame_index, m.source_time = sid, i, round(i * 0.01, 9)
    m.live, m.last_frame = live, i == n - 1
    m.joint_names = [NAMES[k] for k in order]
    m.position = [float(q[i, k]) for k in order]
    m.velocity = [float(dq[i, k]) for k in order]
    m.base_orientation_6d = list(IDENTITY_6D)
    m.root_position = ROOT
    return m


def test_one_clip_per_frame_in_order_with_bad_frames_rejected(model_dir, clip):
    q, dq = clip
    n = len(q)
    order = list(reversed(range(len(NAMES))))  # any joint order is fine: frames carry names
    h = Harness(model_dir)
    try:
        bad_nan = frame_msg(q, dq, 3, n)
        bad_nan.position[2] = float("nan")
        bad_len = frame_msg(q, dq, 5, n)
        bad_len.velocity = bad_len.velocity[:-1]
        bad_name = frame_msg(q, dq, 7, n)
        bad_name.joint_names[0] = "tail_joint"
        for i in range(n):
            h.pub.publish(frame_msg(q, dq, i, n, order=order))
            if i in (3, 5, 7):
                h.pub.publish({3: bad_nan, 5: bad_len, 7: bad_name}[i])
        h.spin_until(lambda: len(h.clips) >= n and h.node.messages_rejected >= 3, "all clips")
        assert [c.frame.frame_index for c in h.clips] == list(range(n))
        assert h.node.messages_in == n and h.node.messages_rejected == 3
        assert set(h.node.rejections) == {
            "/reference/motion:non_finite",
            "/reference/motion:length_mismatch",
            "/reference/motion:unknown_joint",
        }
        rt = EncoderRuntime(model_dir)
        expected = rt.encode(clip_windows(build_frames(q, dq, ROOT), W, 2))
        got = np.array([c.z for c in h.clips])
        assert got.shape == (n, LATENT)
        np.testing.assert_allclose(got, expected, atol=1e-6)
        c = h.clips[0]
        assert c.encoder_id == rt.id and c.window_half == W and not c.future_padded
        assert list(c.frame.joint_names) == [NAMES[k] for k in order]  # the frame is passed through untouched
        h.spin_until(lambda: "published 14" in h.node.state, "status update")
        assert "latency mean" in h.node.state and "p99" in h.node.state
    finally:
        h.close()


def test_live_mode_publishes_each_frame_before_the_next_arrives(model_dir, clip):
    q, dq = clip
    h = Harness(model_dir, live_pad_future=True)
    try:
        for i in range(6):
            h.pub.publish(frame_msg(q, dq, i, len(q), sid="teleop/1", live=True))
            h.spin_until(lambda i=i: len(h.clips) == i + 1, f"clip of live frame {i}")
        assert all(c.future_padded for c in h.clips)
        assert [c.frame.frame_index for c in h.clips] == list(range(6))
    finally:
        h.close()


def test_refuses_to_start_on_a_joint_order_mismatch(model_dir, tmp_path):
    d = str(tmp_path / "m")
    shutil.copytree(model_dir, d)
    meta = json.load(open(os.path.join(d, "metadata.json")))
    meta["joint_names"][0], meta["joint_names"][1] = meta["joint_names"][1], meta["joint_names"][0]
    json.dump(meta, open(os.path.join(d, "metadata.json"), "w"))
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(ModelMetadataError, match="joint order differs"):
            MotionEncoder(context=ctx, parameter_overrides=[Parameter("model_dir", value=d)])
    finally:
        ctx.try_shutdown()
