"""A graph's `process:` key runs several nodes in one OS process on one executor; the nodes stay
separate rclpy nodes exchanging topics, so a lockstep episode is the same, tick for tick, in
either process layout."""

import pytest

from top_bringup.demo import first_seconds
from top_bringup.graph_eval import CONTROL_CHAIN, control_graph, run_clip_graph
from top_core.robots import get_robot
from top_motion.bag import load_clips
from top_policies.evaluation.metrics import episode_metrics
from top_policies.evaluation.runner import ControllerSpec, default_dirs

pytestmark = pytest.mark.graph


def test_the_control_chain_in_one_process_gives_the_same_episode():
    robot = get_robot()
    clip = first_seconds(load_clips("bags/demo_T")[0], 2.0)
    spec = ControllerSpec.parse("top", **default_dirs())
    grouped = control_graph(spec, "unused", processes=CONTROL_CHAIN)
    chain = [n.name for n in grouped.processes()["control_chain"]]
    assert sorted(chain) == sorted(n.name for n in grouped.nodes if n.name in CONTROL_CHAIN)
    assert len(grouped.processes()) == len(grouped.nodes) - 3  # four nodes share one process
    logs = [run_clip_graph(spec, clip, processes=p) for p in (None, CONTROL_CHAIN)]
    metrics = [episode_metrics(log, robot.upper_indices, robot.leg_indices) for log in logs]
    assert logs[0].completed and logs[0].t == logs[1].t
    assert metrics[0] == metrics[1]
