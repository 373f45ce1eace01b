"""The control graph at the paper's 100 Hz (`graph_eval.with_control_period(graph, 0.01)`), in
lockstep: the sim, the time optimizer and the upper-body tracker answer every 0.01 s tick; TOP and
the lower-body policy, trained at 0.02 s, run on every other tick and hold their output between,
and the robot stands through the start of the demo clip."""

import pytest

from tests.graph.helpers import Probe, running
from top_bringup.graph_eval import control_graph, with_control_period
from top_core.robots import get_robot
from top_msgs.msg import JointCommand, MotionFrame, MotionTarget, SimStatus
from top_policies.evaluation.runner import ControllerSpec, default_dirs
from top_ros import qos
from top_ros.conversions import stamp_to_ns

pytestmark = pytest.mark.graph
TICK = 10_000_000  # ns


def test_the_top_graph_at_100_hz_answers_every_tick_and_runs_the_networks_at_50_hz():
    legs = set(get_robot().leg_joint_names)
    spec = ControllerSpec.parse("top", **default_dirs())
    g = with_control_period(control_graph(spec, "bags/demo_T"), 0.01)
    assert {n.name: n.parameters.get("control_period") for n in g.nodes}["sim_bridge"] == 0.01
    with Probe("hz100") as p:
        status, cmds, targets = [], {}, {}
        n = p.node
        n.create_subscription(SimStatus, "/sim/status", status.append, qos.OBSERVE)
        n.create_subscription(
            MotionTarget, "/top/target", lambda m: targets.__setitem__(stamp_to_ns(m.header.stamp), m), qos.OBSERVE
        )

        def on_cmd(m):
            if set(m.joint_names) <= legs:
                cmds[stamp_to_ns(m.header.stamp)] = list(m.position)

        n.create_subscription(JointCommand, "/joint_command", on_cmd, qos.OBSERVE)
        n.create_subscription(MotionFrame, "/reference/motion", lambda _: None, qos.REFERENCE)  # the player waits for 2
        with running(g):
            # this graph's own answers to the first 1.5 s (a sample left over from an earlier graph
            # in this domain must not end the wait early)
            p.wait(
                lambda: all(k * TICK in cmds for k in range(150)) and any(s.sim_time >= 1.5 - 1e-9 for s in status),
                timeout=300,
                what="1.5 s of sim time",
            )
        with p.lock:
            st, legs_cmds, tg = list(status), dict(cmds), dict(targets)
    assert not any(s.fallen for s in st) and max(s.lockstep_timeouts for s in st) == 0
    stamps = sorted(legs_cmds)
    assert stamps[:150] == [k * TICK for k in range(150)]  # every 0.01 s tick answered
    # TOP's dt changes only on its own (even) ticks; the legs' command holds for two ticks
    moving = [k for k in range(0, 148, 2) if not tg[k * TICK].holding]
    assert len(moving) > 50
    assert all(legs_cmds[k * TICK] == legs_cmds[(k + 1) * TICK] for k in moving)
    assert all(tg[k * TICK].applied_dt == tg[(k + 1) * TICK].applied_dt for k in moving)
    assert len({tuple(legs_cmds[k * TICK]) for k in moving}) > 10  # the policy acts
