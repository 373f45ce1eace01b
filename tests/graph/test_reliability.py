"""Reliability of the control graph: bad input on every input topic, kill -9 of each node during a
realtime run (the sim's safe mode, the launcher naming the dead node)."""

import math
import os
import signal
import threading
import time

import pytest
from geometry_msgs.msg import Quaternion
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header

from tests.graph.helpers import Probe, graph, running
from top_bringup.launcher import Launcher
from top_core.robots import get_robot
from top_msgs.msg import JointCommand, MotionFrame, MotionTarget, NodeStatus, SimStatus
from top_ros import qos
from top_ros.conversions import seconds_to_stamp

pytestmark = pytest.mark.graph
ROBOT = get_robot()
UPPER = list(ROBOT.upper_joint_names)


def control_graph(model_dir, mode="realtime", required=True):
    return graph(
        {
            "name": "sim_bridge",
            "executable": "sim_bridge",
            "use_sim_time": False,
            "parameters": {"mode": mode, "controller": "external", "realtime_factor": 1.0},
        },
        {
            "name": "time_optimizer",
            "executable": "time_optimizer",
            "required": required,
            "parameters": {"use_latent": False},
        },
        {"name": "upper_body_tracker", "executable": "upper_body_tracker", "required": required},
        {
            "name": "lower_body_policy",
            "executable": "lower_body_policy",
            "required": required,
            "parameters": {"model_dir": model_dir},
        },
        grace_period=3.0,
    )


class Watcher(Probe):
    def __init__(self, nodes):
        super().__init__("watcher")
        self.status = {}
        self.sim = []
        for n in nodes:
            self.node.create_subscription(
                NodeStatus, f"/{n}/status", lambda m, n=n: self.status.__setitem__(n, m), qos.STATUS
            )
        self.node.create_subscription(SimStatus, "/sim/status", self.sim.append, qos.CONTROL)


def bad_messages():
    nan_js = JointState(name=list(ROBOT.joint_names), position=[math.nan] * 27, velocity=[0.0] * 27)
    short_js = JointState(name=list(ROBOT.joint_names), position=[0.0] * 5, velocity=[0.0] * 5)
    unknown_js = JointState(name=["ghost_joint"], position=[0.0], velocity=[0.0])
    target = dict(joint_names=UPPER, velocity=[0.0] * 15, base_orientation_6d=[1.0, 0, 0, 0, 1.0, 0])
    return {
        ("/joint_command", JointCommand): [
            JointCommand(joint_names=["left_knee_joint"], position=[math.inf]),
            JointCommand(joint_names=["left_knee_joint"], position=[0.1, 0.2]),
            JointCommand(joint_names=["ghost_joint"], position=[0.0]),
        ],
        ("/reference/motion", MotionFrame): [
            MotionFrame(
                source_id="bad", frame_index=0, joint_names=UPPER, position=[math.nan] * 15, velocity=[0.0] * 15
            ),
            MotionFrame(source_id="bad", frame_index=0, joint_names=UPPER, position=[0.0] * 3, velocity=[0.0] * 3),
            MotionFrame(source_id="bad", frame_index=0, joint_names=["ghost"], position=[0.0], velocity=[0.0]),
        ],
        ("/top/target", MotionTarget): [
            MotionTarget(position=[math.nan] * 15, **target),
            MotionTarget(position=[0.0] * 4, **target),
            MotionTarget(**{**target, "joint_names": ["ghost"] * 15}, position=[0.0] * 15),
        ],
        ("/joint_states", JointState): [nan_js, short_js, unknown_js],
        ("/imu", Imu): [Imu(header=Header(stamp=seconds_to_stamp(1e6)), orientation=Quaternion(w=math.nan))],
    }


def test_every_node_rejects_bad_input_counts_it_and_keeps_running(tiny_lower_policy):
    nodes = ["sim_bridge", "time_optimizer", "upper_body_tracker", "lower_body_policy"]
    with Watcher(nodes) as w, running(control_graph(tiny_lower_policy)) as launcher:
        pubs = {
            key: w.node.create_publisher(
                key[1], key[0], qos.CONTROL if key[0] != "/reference/motion" else qos.REFERENCE
            )
            for key in bad_messages()
        }
        # every subscriber of each input, not just the first one that matches
        expected = {"/joint_command": 1, "/reference/motion": 1, "/top/target": 2, "/joint_states": 2, "/imu": 2}
        w.wait(
            lambda: all(p.get_subscription_count() >= expected[k[0]] for k, p in pubs.items()),
            timeout=60,
            what="matching of every input",
        )

        def counted():
            sim = w.sim[-1] if w.sim else None
            return (
                sim is not None
                and sim.rejected_non_finite >= 1
                and sim.rejected_unknown_joint >= 1
                and sim.rejected_length_mismatch >= 1
                and all(
                    n in w.status and w.status[n].messages_rejected >= 2
                    for n in ("time_optimizer", "upper_body_tracker")
                )
                and "lower_body_policy" in w.status
                and w.status["lower_body_policy"].messages_rejected >= 1
            )

        # NOTE: a writer can see a reader before the reader has matched the writer; volatile samples
        # sent in that window are lost, so the bad batch is re-sent until every node has counted it.
        deadline = time.monotonic() + 90
        while not counted() and time.monotonic() < deadline:
            for key, msgs in bad_messages().items():
                for m in msgs:
                    with w.lock:
                        pubs[key].publish(m)
            try:
                w.wait(counted, timeout=2.0, what="rejections counted by every node")
            except AssertionError:
                continue
        assert counted(), f"rejections not counted: sim={w.sim[-1] if w.sim else None} status={w.status}"
        for name, p in launcher.procs.items():
            assert p.popen.poll() is None, f"{name} died on bad input"
        n0 = len(w.sim)
        w.wait(lambda: len(w.sim) > n0 + 10, what="the sim still steps")


@pytest.mark.parametrize("victim", ["time_optimizer", "upper_body_tracker", "lower_body_policy"])
def test_kill_9_a_commander_sends_the_sim_to_safe_mode_and_the_launcher_names_it(tiny_lower_policy, victim):
    lines = []
    spec = control_graph(tiny_lower_policy)
    launcher = Launcher(spec, log=lines.append)
    with Watcher([victim]) as w:
        code = {}
        launcher.start()
        launcher.wait_ready()
        t = threading.Thread(target=lambda: code.setdefault("rc", launcher.supervise()), daemon=True)
        t.start()
        w.wait(
            lambda: w.sim and w.sim[-1].watchdog_state == SimStatus.WATCHDOG_OK and w.sim[-1].command_age >= 0,
            what="commands flowing",
        )
        os.kill(launcher.procs[victim].popen.pid, signal.SIGKILL)
        t.join(timeout=30)
    assert code.get("rc") == 1
    assert any(f"required node {victim!r} died" in line for line in lines), lines[-5:]


def test_sim_enters_damping_within_the_watchdog_period_when_its_commanders_die(tiny_lower_policy):
    spec = control_graph(tiny_lower_policy, required=False)
    with Watcher([]) as w, running(spec) as launcher:
        w.wait(
            lambda: w.sim and w.sim[-1].command_age >= 0 and w.sim[-1].watchdog_state == SimStatus.WATCHDOG_OK,
            what="commands flowing",
        )
        for name in ("upper_body_tracker", "lower_body_policy"):
            os.kill(launcher.procs[name].popen.pid, signal.SIGKILL)
        w.wait(lambda: w.sim[-1].watchdog_state == SimStatus.WATCHDOG_DAMPING, timeout=10, what="damping")
        first = next(s for s in w.sim if s.watchdog_state == SimStatus.WATCHDOG_DAMPING)
        # entered within the 0.1 s watchdog period (plus one control period of granularity)
        assert first.command_age <= 0.1 + 0.02 + 1e-9
        assert launcher.procs["sim_bridge"].popen.poll() is None
