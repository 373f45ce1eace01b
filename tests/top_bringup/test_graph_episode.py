"""graph_eval rebuilds an episode from the recorded topics and ends it where the fast evaluator
does (at the fall, or SETTLE_TICKS ticks past the last frame), however many ticks the
collector heard before the graph was stopped."""

from __future__ import annotations

from types import SimpleNamespace

from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from top_bringup.graph_eval import _episode
from top_core.robots import get_robot
from top_msgs.msg import JointCommand, MotionTarget, StabilityState
from top_policies.evaluation.recorder import SETTLE_TICKS
from top_ros.conversions import ns_to_stamp

P = 20_000_000  # ns per control tick


def collector(ticks: int, complete_from: int) -> SimpleNamespace:
    robot = get_robot()
    up = robot.default_positions[robot.upper_indices].tolist()
    legs = robot.default_positions[robot.leg_indices].tolist()
    col = SimpleNamespace(js={}, target={}, legs={}, gt={}, stab={})
    for i in range(ticks + 1):
        ns = i * P
        col.js[ns] = JointState(name=list(robot.joint_names), position=robot.default_positions.tolist())
        gt = Odometry()
        gt.header.stamp = ns_to_stamp(ns)
        gt.pose.pose.position.z, gt.pose.pose.orientation.w = 0.79, 1.0
        col.gt[ns] = gt
        col.stab[ns] = StabilityState(zmp_valid=True, zmp_inside=True, zml_distance=0.05)
        col.target[ns] = MotionTarget(
            joint_names=list(robot.upper_joint_names), position=up, applied_dt=0.01, motion_complete=i >= complete_from
        )
        col.legs[ns] = JointCommand(joint_names=list(robot.leg_joint_names), position=legs)
    return col


def test_a_completed_episode_ends_settle_ticks_past_the_last_frame_however_long_the_collector_listened():
    spec = SimpleNamespace()
    clip = SimpleNamespace(source_id="synthetic/0")
    short = _episode(spec, clip, collector(10 + SETTLE_TICKS + 3, 10), 100, 10 * P * 1e-9 + 0.02, None)
    long = _episode(spec, clip, collector(10 + SETTLE_TICKS + 40, 10), 100, 10 * P * 1e-9 + 0.02, None)
    assert len(short.t) == len(long.t) == 10 + SETTLE_TICKS
    assert short.completed and long.completed and short.t == long.t


def test_a_fall_ends_the_episode_at_the_fall():
    log = _episode(SimpleNamespace(), SimpleNamespace(source_id="s"), collector(80, 1000), 100, None, 0.5)
    assert not log.completed and log.fell_at == 0.5 and log.t[-1] == 0.5 and len(log.t) == 25


def test_a_sample_lost_mid_episode_is_an_error_never_a_shorter_episode():
    import pytest

    clip = SimpleNamespace(source_id="synthetic/lost")
    for topic, lose in (("/joint_states", "js"), ("/sim/ground_truth", "gt"), ("/joint_command", "legs")):
        col = collector(40, 10)
        del getattr(col, lose)[12 * P]
        with pytest.raises(RuntimeError, match=f"lost {topic}.*later ticks arrived"):
            _episode(SimpleNamespace(), clip, col, 100, 10 * P * 1e-9 + 0.02, None)
    col = collector(40, 10)
    del col.target[12 * P]
    with pytest.raises(RuntimeError, match="lost /top/target at sim time 0.24"):
        _episode(SimpleNamespace(), clip, col, 100, 10 * P * 1e-9 + 0.02, None)


def test_a_tick_the_sim_never_answered_ends_the_episode_there():
    col = collector(20, 1000)  # no completion: the graph stopped while the motion ran
    for ns in (20 * P, 21 * P):
        col.js.pop(ns, None)
        col.gt.pop(ns, None)
    col.target[20 * P] = col.target[19 * P]
    log = _episode(SimpleNamespace(), SimpleNamespace(source_id="s"), col, 100, None, None)
    assert len(log.t) == 19 and not log.completed


def test_max_time_ends_the_episode_where_the_fast_evaluator_does_however_long_the_collector_listened():
    # the fast evaluator ticks while sim time < max_time: targets at 0 .. 0.48 s, rows up to 0.5 s
    short = _episode(SimpleNamespace(), SimpleNamespace(source_id="s"), collector(30, 1000), 100, None, None, 0.5)
    long = _episode(SimpleNamespace(), SimpleNamespace(source_id="s"), collector(80, 1000), 100, None, None, 0.5)
    assert len(short.t) == len(long.t) == 25 and short.t[-1] == 0.5 and not short.completed


def test_with_control_period_sets_the_tick_and_runs_the_networks_at_their_own_period():
    from top_bringup.graph_eval import control_graph, with_control_period
    from top_policies.evaluation.runner import ControllerSpec, default_dirs

    g = control_graph(ControllerSpec.parse("top", **default_dirs()), "bag")
    assert with_control_period(g, 0.02) is g
    params = {n.name: n.parameters for n in with_control_period(g, 0.01).nodes}
    assert params["sim_bridge"]["control_period"] == 0.01 and params["sim_bridge"]["mode"] == "lockstep"
    for name in ("time_optimizer", "lower_body_policy"):
        assert params[name]["control_period"] == 0.01 and params[name]["policy_period"] == 0.02
    assert "control_period" not in params["upper_body_tracker"] and "control_period" not in params["bag_player"]


def _decisions(complete_from: int, fall_at: float | None, ticks: int = 160, max_time: float = 200.0):
    """Every outcome EpisodeOutcome decides over every interleaving of what the collector may
    have heard: the first k targets and the first m statuses, in any proportion."""
    from top_bringup.graph_eval import EpisodeOutcome

    targets = {i * P: i >= complete_from for i in range(ticks)}
    statuses = [
        (round((i + 1) * 0.02, 2), fall_at is not None and (i + 1) * 0.02 >= fall_at - 1e-9) for i in range(ticks)
    ]
    decided = set()
    for k in range(0, ticks + 1, 3):
        for m in range(0, ticks + 1, 3):
            out = EpisodeOutcome(max_time)
            if out.update(dict(list(targets.items())[:k]), statuses[:m]):
                decided.add((out.fell_at, out.complete_at))
    return decided


def test_the_outcome_does_not_depend_on_the_order_targets_and_statuses_arrive_in():
    # completion at tick 100 (2.02 s), the episode's end (2.50 s) at the 25th complete tick; the robot
    # falls at 2.66 s, after the end: the episode succeeded, however far the statuses ran ahead
    # of the targets (on a loaded machine a fall status could arrive before the targets that
    # end the episode, and the run was scored as a fall)
    assert _decisions(100, 2.66) == {(None, 2.02)}
    # a fall before the end is a fall, whichever arrived first
    assert _decisions(100, 2.30) == {(2.3, 2.02)}
    assert _decisions(1000, 1.0) == {(1.0, None)}
    # max_time ends an episode that never completes; a fall past it does not count
    assert _decisions(1000, 2.0, max_time=1.5) == {(None, None)}


def test_a_fall_status_is_not_decided_before_the_targets_up_to_it_are_heard():
    from top_bringup.graph_eval import EpisodeOutcome

    out = EpisodeOutcome(200.0)
    targets = {i * P: i >= 100 for i in range(111)}  # to 2.20 s: the episode's end (2.50 s) not yet known
    assert not out.update(targets, [(2.66, True)]) and out.fell_at is None
    targets.update({i * P: True for i in range(111, 126)})
    assert out.update(targets, [(2.66, True)]) and out.fell_at is None and abs(out.end_t - 2.50) < 1e-9
