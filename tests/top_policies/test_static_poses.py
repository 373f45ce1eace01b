"""The static-pose sweep: keyposes are a clip's rest stretches, the hold clip is quasi-static and
ends at rest, and a fall is attributed to the support, the torque limits or the controller."""

from types import SimpleNamespace

import numpy as np
import pytest

from top_core.errors import InvalidInputError
from top_core.robots import get_robot
from top_motion.clip import Clip
from top_policies.evaluation.static_poses import (
    Keypose,
    SaturationMeter,
    every_kth,
    failure_reason,
    hold_clip,
    keyposes,
    summary,
    sweep,
)

ROBOT = get_robot()
UPPER = list(ROBOT.upper_joint_names)
REST = ROBOT.default_positions[ROBOT.upper_indices]


def clip_with_rests(rests: list[tuple[float, float]], duration: float = 4.0) -> Clip:
    """The stance, then for each (start, end) s a move to a distinct pose held over [start, end]."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    q = np.tile(REST, (len(t), 1))
    dq = np.zeros_like(q)
    moving = np.ones(len(t), bool)
    moving[: int(0.3 / 0.01)] = False  # rest at the stance at the clip's start: not a keypose
    for k, (a, b) in enumerate(rests):
        sel = (t >= a) & (t <= b)
        q[sel, 3] = REST[3] + 0.2 * (k + 1)
        moving[sel] = False
    dq[moving, 3] = 1.0
    return Clip("T/test/0000", "test", tuple(UPPER), q, dq)


def test_keyposes_are_the_rest_stretches_away_from_the_clip_start():
    poses = keyposes([clip_with_rests([(1.0, 1.5), (2.0, 2.1), (3.0, 3.4)])], UPPER)
    # the 0.1 s rest is too short; the stance at the start is excluded
    assert [p.time for p in poses] == [1.25, 3.2]
    assert poses[0].upper_q[3] == pytest.approx(REST[3] + 0.2)
    with pytest.raises(InvalidInputError, match="no joint"):
        keyposes([Clip("x", "t", ("a", "b"), np.zeros((3, 2)), np.zeros((3, 2)))], UPPER)


def test_every_kth_keeps_the_ends_and_at_most_the_asked_number():
    poses = [Keypose(str(i), 0.0, REST) for i in range(10)]
    picked = every_kth(poses, 4)
    assert len(picked) == 4 and picked[0].source_id == "0" and picked[-1].source_id == "9"
    assert len(every_kth(poses, 0)) == 10


def test_hold_clip_moves_no_joint_faster_than_the_ramp_speed_and_ends_at_rest_on_the_pose():
    target = REST.copy()
    target[3] += 1.5
    c = hold_clip(Keypose("T/x", 1.0, target), REST, UPPER, ramp_speed=0.5, hold=5.0)
    assert np.abs(c.velocities).max() <= 0.5 + 1e-9
    assert np.abs(c.velocities).max() > 0.49  # the ramp is as short as the speed allows
    assert np.allclose(c.positions[-1], target) and np.allclose(c.positions[0], REST)
    assert c.metadata["ramp_s"] == pytest.approx(1.875 * 1.5 / 0.5)
    assert c.duration == pytest.approx(c.metadata["ramp_s"] + 5.0, abs=0.011)
    rest_frames = c.positions[c.velocities.any(axis=1) == 0]
    assert len(rest_frames) >= 500  # 5 s at rest
    # numerical derivative of the positions matches the velocities
    assert np.allclose(np.gradient(c.positions[:, 3], 0.01)[5:-600], c.velocities[5:-600, 3], atol=1e-3)


def test_failure_reason_prefers_support_then_torque_then_control():
    assert failure_reason(-0.01, 0.0) == "outside_support"
    assert failure_reason(float("nan"), 0.0) == "outside_support"
    assert failure_reason(0.02, 0.2) == "torque_limit"
    assert failure_reason(0.02, 0.01) == "control"


def test_the_saturation_meter_counts_ticks_with_a_leg_joint_at_its_limit_up_to_the_fall():
    limits = ROBOT.torque_limits
    meter = SaturationMeter(ROBOT.leg_indices, limits)
    for i, scale in enumerate((0.1, 0.99, 0.5, 1.0)):
        tau = np.zeros(27)
        tau[ROBOT.leg_indices[0]] = scale * limits[ROBOT.leg_indices[0]]
        meter(SimpleNamespace(time=0.02 * (i + 1), state=lambda tau=tau: SimpleNamespace(tau=tau)))
    assert meter.share() == 0.5 and meter.share(until=0.04) == 0.5 and meter.share(until=0.02) == 0.0


def test_sweep_rows_and_summary():
    poses = [Keypose("T/a", 1.0, REST), Keypose("T/b", 2.0, REST + 0.1)]

    def run_episode(clip, on_tick):
        falls = clip.source_id.startswith("static/T/b")
        for k in range(5):
            on_tick(SimpleNamespace(time=0.02 * k, state=lambda: SimpleNamespace(tau=np.zeros(27))))
        return SimpleNamespace(fell_at=0.5 if falls else None, completed=not falls)

    rows = sweep(
        run_episode,
        poses,
        REST,
        UPPER,
        support_margin=lambda q: 0.03,
        meter_factory=lambda: SaturationMeter(ROBOT.leg_indices, ROBOT.torque_limits),
    )
    assert [r["held"] for r in rows] == [True, False]
    assert rows[1]["reason"] == "control" and rows[0]["reason"] is None and rows[1]["fell_at"] == 0.5
    s = summary(rows)
    assert s["poses"] == 2 and s["held"] == 1 and s["held_share"] == 0.5 and s["reasons"]["control"] == 1
