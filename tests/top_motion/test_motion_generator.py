"""Generator: limits, velocity, self-collision, determinism, metadata, and T harder than M."""

from __future__ import annotations

import math

import numpy as np
import pytest

from top_core.errors import ConfigError, UnknownNameError
from top_motion.clip import DT, MAX_FRAMES, finite_difference
from top_motion.generator import (
    CATEGORIES,
    POSITION_QUANTUM,
    SETS,
    GeneratorConfig,
    MotionGenerator,
    min_jerk,
    quantize,
    sudden_stop_profile,
)
from top_motion.kinematics import UpperBodyKinematics

SEED = 11


@pytest.fixture(scope="module")
def kin():
    return UpperBodyKinematics()


@pytest.fixture(scope="module")
def gens(kin):
    return {s: MotionGenerator(s, kinematics=kin) for s in SETS}


@pytest.fixture(scope="module")
def clips(gens):
    """One clip per category of each set (index i -> category i)."""
    return {s: [g.clip(i, SEED, "val") for i in range(len(CATEGORIES[s]))] for s, g in gens.items()}


def all_clips(clips):
    return [c for s in SETS for c in clips[s]]


def test_every_category_is_generated_with_its_metadata(clips):
    for s in SETS:
        assert [c.category for c in clips[s]] == list(CATEGORIES[s])
        for i, c in enumerate(clips[s]):
            m = c.metadata
            assert c.source_id == f"{s}/{c.category}/val-{i:04d}" == m["source_id"]
            assert m["set"] == s and m["split"] == "val" and m["category"] == c.category and m["seed"] == SEED
            assert m["frames"] == c.frames <= MAX_FRAMES
            assert m["duration_s"] == pytest.approx((c.frames - 1) * DT)
            assert m["peak_joint_speed"] == pytest.approx(np.abs(c.velocities).max(), abs=1e-4)
            ranges = c.positions.max(axis=0) - c.positions.min(axis=0)
            assert m["amplitude"] == pytest.approx(ranges.max(), abs=1e-4)
            assert m["amplitude_joint"] == c.joint_names[int(np.argmax(ranges))]
            assert m["peak_hand_speed"] > 0


def test_sets_use_different_categories():
    names = [c for s in SETS for c in CATEGORIES[s]]
    assert len(names) == len(set(names))


def test_random_poses_reach_far_beyond_m_and_t(gens, kin):
    """Set R exists to cover postures M and T never visit: over a few clips its keyposes span more
    than a third of every joint's safe range, and it is generated deterministically too."""
    r = [gens["R"].clip(i, SEED, "train") for i in range(4)]
    q = np.concatenate([c.positions for c in r])
    span = (q.max(axis=0) - q.min(axis=0)) / (kin.safe_upper - kin.safe_lower)
    assert np.all(span > 0.35), dict(zip(kin.joint_names, np.round(span, 2), strict=True))
    assert np.array_equal(gens["R"].clip(2, SEED, "train").positions, r[2].positions)


def test_positions_stay_inside_limits_with_margin(clips, kin):
    for c in all_clips(clips):
        assert c.joint_names == kin.joint_names
        assert np.all(np.isfinite(c.positions))
        assert np.all(c.positions >= kin.lower + 0.05 - 1e-6), c.source_id
        assert np.all(c.positions <= kin.upper - 0.05 + 1e-6), c.source_id


def test_velocity_is_the_finite_difference_and_below_the_limits(clips, kin):
    for c in all_clips(clips):
        assert np.allclose(c.velocities, finite_difference(c.positions), rtol=0, atol=1e-9), c.source_id
        assert np.all(np.abs(c.velocities) <= 0.8 * kin.velocity_limits), c.source_id


def test_clips_start_and_end_at_rest(clips, kin):
    for c in all_clips(clips):
        assert np.allclose(c.positions[0], kin.rest, atol=POSITION_QUANTUM)
        assert np.allclose(c.positions[-1], kin.rest, atol=POSITION_QUANTUM)
        assert np.abs(c.velocities[0]).max() < 1e-9 and np.abs(c.velocities[-1]).max() < 1e-9


def test_no_self_collision_at_any_frame(clips, kin):
    for c in all_clips(clips):
        assert kin.first_collision(c.positions, stride=1) is None, c.source_id


def test_self_collision_check_sees_an_arm_in_the_chest(kin):
    q = kin.rest.copy()
    q[kin.role["left"]["shoulder_roll"]] = -0.6  # adducted through the torso
    assert any("torso_link" in pair for pair in kin.collisions(q))
    assert kin.collisions(kin.rest) == []


def test_ik_reaches_a_point_in_front(kin):
    target = np.array([0.3, 0.2, 1.0])
    start = kin.rest.copy()
    start[kin.role["left"]["shoulder_pitch"]] = -0.7
    start[kin.role["left"]["elbow"]] = 0.5
    res = kin.solve(start, {"left": target}, posture=start)
    assert res.converged
    assert np.linalg.norm(kin.hand_positions(res.q)[0] - target) < 2e-3
    assert kin.within_limits(res.q)


def test_generation_is_deterministic_and_streams_differ(gens, clips):
    g = gens["T"]
    again = g.clip(1, SEED, "val")
    assert np.array_equal(again.positions, clips["T"][1].positions)
    assert again.metadata == clips["T"][1].metadata
    other_seed = g.clip(1, SEED + 1, "val")
    other_split = g.clip(1, SEED, "test")
    for c in (other_seed, other_split):
        assert c.frames != again.frames or not np.array_equal(c.positions, again.positions)


def test_t_is_faster_and_larger_than_m(clips):
    def stat(s, key):
        return np.array([c.metadata[key] for c in clips[s]])

    assert np.median(stat("T", "peak_joint_speed")) > 2.5 * np.median(stat("M", "peak_joint_speed"))
    assert stat("T", "peak_joint_speed").min() > stat("M", "peak_joint_speed").max()
    assert np.median(stat("T", "peak_hand_speed")) > 2.0 * np.median(stat("M", "peak_hand_speed"))
    assert np.median(stat("T", "amplitude")) > np.median(stat("M", "amplitude"))


def test_profiles_and_quantization():
    tau = np.linspace(0, 1, 101)
    s = min_jerk(tau)
    assert s[0] == 0 and s[-1] == pytest.approx(1) and np.all(np.diff(s) >= 0)
    stop = sudden_stop_profile(100, 0.3, 0.08)
    assert stop[-1] == pytest.approx(1) and np.all(np.diff(stop) >= -1e-15)
    assert np.diff(stop)[-4:].max() < np.diff(stop).max() / 2  # it does stop
    rng = np.random.default_rng(0)
    p = np.cumsum(rng.normal(0, 0.01, (50, 3)), axis=0)
    q, v = quantize(p)
    assert np.abs(q - p).max() <= POSITION_QUANTUM / 2 + 1e-15
    assert np.array_equal(np.round(q / POSITION_QUANTUM), q / POSITION_QUANTUM)
    assert np.allclose(v, np.gradient(q, DT, axis=0), rtol=0, atol=1e-10)


def test_bad_arguments_are_refused(gens):
    with pytest.raises(UnknownNameError, match="valid|Available"):
        MotionGenerator("X")
    with pytest.raises(UnknownNameError):
        gens["M"].clip(0, 0, "training")
    with pytest.raises(UnknownNameError):
        gens["M"].clip(0, 0, "val", category="dance")
    for bad in (
        {"min_duration": math.nan},
        {"min_duration": 9.0, "max_duration": 8.0},
        {"max_duration": 20.0},
        {"velocity_fraction": math.nan},
        {"collision_margin": -0.1},
    ):
        with pytest.raises(ConfigError):
            GeneratorConfig(**bad)
