"""Baseline re-timers (speed limit, ZMP preview) and the pinocchio centroidal model."""

import mujoco
import numpy as np
import pytest

from top_core.centroidal import CentroidalModel
from top_core.errors import ConfigError
from top_core.retiming import DT_MAX, ReferenceBuffer, TimeOptimizerCore
from top_core.retiming.retimers import SpeedLimit, ZmpPreview, make_retimer
from top_core.robots import get_robot

ROBOT = get_robot()
UP = ROBOT.upper_indices
UPPER = list(ROBOT.upper_joint_names)
PITCH = [UPPER.index("left_shoulder_pitch_joint"), UPPER.index("right_shoulder_pitch_joint")]
ROLL = [UPPER.index("left_shoulder_roll_joint"), UPPER.index("right_shoulder_roll_joint")]


@pytest.fixture(scope="module")
def centroidal():
    return CentroidalModel(ROBOT)


def buffer_of(speeds, joint=3, n=None, final=True):
    """A 15-joint buffer whose ``joint`` moves at speeds[i] rad/s (source time) at frame i."""
    b = ReferenceBuffer()
    q = ROBOT.default_positions[UP].copy()
    for i, v in enumerate(speeds):
        dq = np.zeros(15)
        dq[joint] = v
        b.append(q.copy(), dq, last=final and i == len(speeds) - 1)
        q[joint] += v * 0.01
    return b


def test_speed_limit_dt_is_the_ratio_of_the_fastest_joint_to_the_limit():
    sl = SpeedLimit(1.0, horizon=3, lookahead=0.0)
    b = buffer_of([0.5] * 50 + [3.0] * 50)
    assert sl.chunk(b, 0.0) == pytest.approx([0.01] * 3)  # below the limit: the original speed
    assert sl.chunk(b, 0.6) == pytest.approx([0.03] * 3)  # 3 rad/s against 1 rad/s: three times slower
    assert SpeedLimit(0.3, horizon=1, lookahead=0.0).chunk(b, 0.6)[0] == pytest.approx(0.1)  # clamped to DT_MAX


def test_speed_limit_looks_ahead_and_advances_its_chunk_at_the_chosen_speed():
    b = buffer_of([0.5] * 50 + [2.0] * 50)
    # 0.3 s ahead of t = 0.25 the fast part starts at 0.5: slowed before it arrives
    assert SpeedLimit(1.0, horizon=1, lookahead=0.3).chunk(b, 0.25)[0] == pytest.approx(0.02)
    assert SpeedLimit(1.0, horizon=1, lookahead=0.1).chunk(b, 0.25)[0] == pytest.approx(0.01)
    # without look-ahead: the 10-tick chunk from t = 0.3 reaches the fast part at tick 10 (0.02 s
    # ticks at the original speed advance 0.02 s of source time each)
    c = SpeedLimit(1.0, horizon=12, lookahead=0.0).chunk(b, 0.3)
    assert c[:10] == pytest.approx([0.01] * 10) and c[10:] == pytest.approx([0.02] * 2)


def test_a_reference_that_barely_moves_is_never_slowed():
    core = TimeOptimizerCore("speed_limit", dt_source=SpeedLimit(1.0).predict)
    for i, v in enumerate([0.29] * 300):
        core.add_frame("slow", i, np.full(15, v * 0.01 * i), np.full(15, v), last=i == 299)
    dts = [core.tick().applied_dt for _ in range(200)]
    assert max(dts) == pytest.approx(0.01)


def test_live_buffers_grow_and_the_newest_frame_is_recomputed():
    sl = SpeedLimit(1.0, horizon=1, lookahead=1.0)
    b = buffer_of([0.5] * 10, final=False)
    assert sl.chunk(b, 0.0)[0] == pytest.approx(0.01)
    dq = np.zeros(15)
    dq[3] = 4.0
    b.append(b.positions[-1], dq)  # a fast frame arrives: the next chunk sees it
    assert sl.chunk(b, 0.0)[0] == pytest.approx(0.04)


def test_retimer_settings_are_checked():
    with pytest.raises(ConfigError, match="speed_limit"):
        SpeedLimit(0.0)
    with pytest.raises(ConfigError, match="lookahead"):
        SpeedLimit(1.0, lookahead=-1.0)
    with pytest.raises(ConfigError, match="not one of"):
        make_retimer("fastest")
    with pytest.raises(ConfigError, match="robot description"):
        make_retimer("zmp_preview")


@pytest.mark.parametrize("payload_kg", [0.0, 3.0])
def test_centroidal_model_matches_mujoco_com_and_support_polygon(centroidal, payload_kg):
    """The same CoM and mass as the simulator's model, with and without a payload at the hands."""
    from top_sim_bridge.config import SimConfig
    from top_sim_bridge.simulator import Simulator

    if payload_kg:
        centroidal = CentroidalModel(ROBOT, payload_kg=payload_kg)
    rng = np.random.default_rng(0)
    upper = ROBOT.default_positions[UP] + rng.uniform(-0.4, 0.4, 15)
    sim = Simulator(SimConfig(fixed_base=True, payload_kg=payload_kg))
    d = sim.data
    d.qpos[sim.robot_model.qpos_idx] = np.concatenate([ROBOT.default_positions[ROBOT.leg_indices], upper])
    mujoco.mj_kinematics(sim.model, d)
    mujoco.mj_comPos(sim.model, d)
    # the fixed-base twin floats 0.05 m higher than the standing base
    base_shift = d.xpos[sim.robot_model.base_body] - np.array([0.0, 0.0, ROBOT.default_base_height])
    assert centroidal.com(upper) == pytest.approx(d.subtree_com[0] - base_shift, abs=1e-6)
    assert centroidal.mass == pytest.approx(float(sim.model.body_mass.sum()), rel=1e-9)
    poly = centroidal.support_polygon
    assert len(poly) == 4 and poly[:, 1].min() < -0.1 < 0.1 < poly[:, 1].max()  # both feet, ~0.3 m apart
    assert centroidal.margin(np.zeros(2)) > 0.05 > centroidal.margin(np.array([0.09, 0.0]))


def test_zmp_offset_scales_with_the_square_of_the_playback_rate(centroidal):
    q = ROBOT.default_positions[UP]
    dq, ddq = np.zeros(15), np.zeros(15)
    dq[ROLL] = (2.0, -2.0)  # both shoulders rolling out
    ddq[PITCH] = (8.0, 8.0)  # both arms swinging forward
    s1 = centroidal.sample(q, dq, ddq)
    s2 = centroidal.sample(q, 2 * dq, 4 * ddq)
    assert np.linalg.norm(s1.offset) > 1e-3
    # r^2 up to the vertical acceleration in the denominator (g + c''_z), a few per cent here
    assert s2.offset == pytest.approx(4 * s1.offset, rel=0.1)
    still = centroidal.sample(q, np.zeros(15), np.zeros(15))
    assert still.offset == pytest.approx([0.0, 0.0]) and centroidal.max_rate_squared(still, 0.02) == np.inf
    r2 = centroidal.max_rate_squared(s1, 0.02)
    assert 0.0 < r2 < np.inf
    # at the largest rate the predicted ZMP sits exactly at the margin
    assert centroidal.margin(s1.com[:2] + r2 * s1.offset) == pytest.approx(0.02, abs=1e-9)


def test_zmp_preview_slows_a_fast_swing_and_not_a_slow_one(centroidal):
    def swing(freq, amp=1.2, seconds=2.0):
        b = ReferenceBuffer()
        t = np.arange(int(seconds / 0.01) + 1) * 0.01
        for i, ti in enumerate(t):
            q = ROBOT.default_positions[UP].copy()
            dq = np.zeros(15)
            w = 2 * np.pi * freq
            q[PITCH] += amp * np.sin(w * ti)
            dq[PITCH] = amp * w * np.cos(w * ti)
            b.append(q, dq, last=i == len(t) - 1)
        return b

    zp = ZmpPreview(centroidal, margin=0.02, horizon=1)
    slow, fast = swing(0.1), swing(1.5)
    slow_dt = [zp.chunk(slow, s)[0] for s in np.arange(0.0, 1.9, 0.1)]
    fast_dt = [zp.chunk(fast, s)[0] for s in np.arange(0.0, 1.9, 0.1)]
    assert max(slow_dt) == pytest.approx(0.01)
    assert max(fast_dt) > 0.02
    # a margin the static pose cannot keep: the slowest dt
    assert ZmpPreview(centroidal, margin=0.15, horizon=1).chunk(slow, 0.0)[0] == pytest.approx(DT_MAX)


def test_the_per_frame_cache_follows_the_playhead_and_gives_what_a_fresh_retimer_gives():
    from top_core.retiming.playhead import ReferenceBuffer
    from top_core.retiming.retimers import SpeedLimit

    rng = np.random.default_rng(0)
    buf = ReferenceBuffer()
    for _ in range(3000):
        buf.append(rng.normal(size=3), rng.normal(0.0, 1.5, size=3))
    running = SpeedLimit(1.0)
    for t in np.arange(0.0, 25.0, 0.37):
        got = running.chunk(buf, t)
        assert np.array_equal(got, SpeedLimit(1.0).chunk(buf, t))
        assert len(running._frame_dt) <= 10 * 2 + 31 + 2  # the look-ahead, not the clip
    buf.forget_before(2000)  # frames behind the playhead can go; the chunk never reads them
    assert np.array_equal(running.chunk(buf, 25.0), SpeedLimit(1.0).chunk(buf, 25.0))
