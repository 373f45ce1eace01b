"""Shared fixtures. Every test run gets its own ROS_DOMAIN_ID so that concurrent runs on one
machine never see each other's topics; DDS stays on loopback (dds/fastdds_localhost.xml)."""

from __future__ import annotations

import os
import random

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(ROOT, "dds", "fastdds_localhost.xml"))
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# NOTE: MuJoCo picks its GL backend at import: set it before anything imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
# One domain per test run (IDs 100-199 are ours; tools and helpers use others).
os.environ["ROS_DOMAIN_ID"] = str(100 + (os.getpid() + random.randrange(1000)) % 100)


@pytest.fixture
def root() -> str:
    return ROOT


@pytest.fixture
def ctx():
    """An rclpy context of its own on this run's domain, for in-process node tests."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    yield context
    rclpy.try_shutdown(context=context)


def _robot():
    from top_core.robots import get_robot

    return get_robot()


class SynthClip:
    """A smooth synthetic upper-body clip (all joints swing together) for tests that need motion."""

    def __init__(self, i, frames=600, amp=0.4):
        robot = _robot()
        t = np.arange(frames) * 0.01
        self.positions = robot.default_positions[12:] + amp * np.sin(2 * np.pi * 0.3 * t + i)[:, None]
        self.velocities = np.gradient(self.positions, 0.01, axis=0)
        self.source_id = f"synthetic/{i}"
        self.joint_names = tuple(robot.upper_joint_names)


@pytest.fixture(scope="session")
def tiny_lower_policy(tmp_path_factory):
    """A one-iteration lower-body policy without latent: real shapes and metadata, no skill."""
    from top_policies.lower_body.config import LowerBodyEnvConfig, LowerBodyTrainConfig, PPOConfig
    from top_policies.lower_body.env import MotionLibrary
    from top_policies.lower_body.train import train

    out = str(tmp_path_factory.mktemp("tiny_lower"))
    cfg = LowerBodyTrainConfig(
        env=LowerBodyEnvConfig(num_envs=4, use_latent=False),
        ppo=PPOConfig(iterations=1, num_steps_per_env=4, save_interval=1),
    )
    train(cfg, out, MotionLibrary.from_clips([SynthClip(i) for i in range(2)]))
    return out
