"""The committed TOP models on a reference that barely moves: never slowed (the product's promise:
keep the easy motion at full speed)."""

import os

import numpy as np
import pytest

from top_core.robots import get_robot
from top_motion.clip import Clip
from top_policies.evaluation.runner import ControllerSpec, Evaluator, default_dirs

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def slow_clip(seconds=6.0, peak=0.25):
    """Every upper-body joint below 0.3 rad/s: slow sines around the default pose."""
    robot = get_robot()
    t = np.arange(int(seconds / 0.01) + 1) * 0.01
    q = np.tile(robot.default_positions[robot.upper_indices], (len(t), 1))
    dq = np.zeros_like(q)
    w = 2 * np.pi * 0.2
    for j in range(15):
        amp = peak / w * (0.6 + 0.4 * (j % 3) / 2)
        q[:, j] += amp * np.sin(w * t + j)
        dq[:, j] = amp * w * np.cos(w * t + j)
    assert np.abs(dq).max() < 0.3
    return Clip("test/slow/0", "slow", tuple(robot.upper_joint_names), q, dq)


@pytest.mark.parametrize("controller", ["top", "stiff_stance+top"])
def test_a_reference_that_barely_moves_is_never_slowed(controller):
    dirs = {k: os.path.join(ROOT, os.path.relpath(v, os.environ.get("TOP_ROOT", "."))) for k, v in default_dirs().items()}
    spec = ControllerSpec.parse(controller, **dirs)
    if not os.path.exists(os.path.join(spec.top_dir, "policy.onnx")):
        pytest.fail(f"{spec.top_dir} has no committed policy")
    log = Evaluator(spec).run_clip(slow_clip())
    assert log.completed and log.fell_at is None
    assert max(log.applied_dt) <= 0.012, f"{controller}: dt up to {max(log.applied_dt):.4f} s on a slow clip"
