"""sim_bridge as a process: topics, lockstep determinism, realtime standing, watchdog and
rejections seen from outside, and a loopback-only network footprint."""

import ipaddress

import numpy as np
import psutil
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from tests.graph.helpers import Probe, graph, running
from top_core.robots import get_robot
from top_msgs.msg import JointCommand, SimStatus
from top_msgs.srv import Reset
from top_ros import qos

pytestmark = pytest.mark.graph
ROBOT = get_robot()


def sim_node(**params):
    return {"name": "sim_bridge", "executable": "sim_bridge", "use_sim_time": False, "parameters": params}


class Recorder(Probe):
    def __init__(self):
        super().__init__("recorder")
        self.status, self.js, self.imu, self.clock = [], [], [], []
        n = self.node
        n.create_subscription(SimStatus, "/sim/status", self.status.append, qos.CONTROL)
        n.create_subscription(JointState, "/joint_states", self.js.append, qos.CONTROL)
        n.create_subscription(Imu, "/imu", self.imu.append, qos.CONTROL)
        n.create_subscription(Clock, "/clock", self.clock.append, qos.CLOCK)


class Commander(Recorder):
    """Answers every new /joint_states with a full-body command stamped with the state's stamp."""

    def __init__(self, until: float, swing: float = 0.3):
        super().__init__()
        self.until = until
        self.swing = swing
        self.pub = self.node.create_publisher(JointCommand, "/joint_command", qos.CONTROL)
        self.node.create_subscription(JointState, "/joint_states", self.answer, qos.CONTROL)
        self.last = None

    def answer(self, js: JointState):
        t = js.header.stamp.sec + js.header.stamp.nanosec * 1e-9
        key = (js.header.stamp.sec, js.header.stamp.nanosec)
        if key == self.last or t >= self.until:
            return
        self.last = key
        q = ROBOT.default_positions.copy()
        q[ROBOT.upper_indices] += self.swing * np.sin(2 * np.pi * 0.5 * t)
        self.send(js.header, q)

    def send(self, header, q: np.ndarray) -> None:
        """The answer to the state stamped ``header``: one full-body command."""
        self.pub.publish(JointCommand(header=header, joint_names=list(ROBOT.joint_names), position=q.tolist()))


def test_hold_stands_60s_in_lockstep_and_publishes_every_topic():
    with Recorder() as rec:
        # no duration: the sim must still be running when its sockets are read
        with running(graph(sim_node(mode="lockstep", controller="hold"))) as launcher:
            rec.wait(lambda: rec.status and rec.status[-1].sim_time >= 59.99, timeout=120, what="60 s of sim time")
            proc = launcher.procs["sim_bridge"].popen
            conns = psutil.Process(proc.pid).net_connections(kind="inet")
        last = rec.status[-1]
        assert not any(s.fallen for s in rec.status) and not last.fault and last.mujoco_warnings == 0
        assert rec.js and rec.imu and rec.clock
        assert list(rec.js[-1].name) == list(ROBOT.joint_names)
    # The DDS profile keeps every socket on loopback.
    assert conns, "the node should hold some DDS sockets"
    for c in conns:
        assert ipaddress.ip_address(c.laddr.ip).is_loopback, f"socket bound to {c.laddr}"
        if c.raddr:
            assert ipaddress.ip_address(c.raddr.ip).is_loopback, f"socket connected to {c.raddr}"


def test_hold_stands_60s_in_realtime_mode():
    with Recorder() as rec:
        with running(graph(sim_node(mode="realtime", controller="hold", duration=60.0, realtime_factor=4.0))):
            rec.wait(lambda: rec.status and rec.status[-1].sim_time >= 59.99, timeout=120, what="60 s of sim time")
        assert not any(s.fallen for s in rec.status)
        assert rec.status[-1].mode == "realtime"


class SplitCommander(Commander):
    """Commander's motion sent as a real graph sends it, upper body and legs in two messages;
    with ``stale``, between the two, a different upper-body command stamped with the previous
    state: the late duplicate of an older answer."""

    def __init__(self, until: float, stale: bool):
        super().__init__(until)
        self.stale = stale
        self.previous = None

    def send(self, header, q: np.ndarray) -> None:
        upper, legs = list(ROBOT.upper_joint_names), list(ROBOT.leg_joint_names)
        up, lg = q[ROBOT.upper_indices].tolist(), q[ROBOT.leg_indices].tolist()
        self.pub.publish(JointCommand(header=header, joint_names=upper, position=up))
        if self.stale and self.previous is not None:
            wrong = (np.asarray(up) - 0.5).tolist()
            self.pub.publish(JointCommand(header=self.previous, joint_names=upper, position=wrong))
        self.pub.publish(JointCommand(header=header, joint_names=legs, position=lg))
        self.previous = header


def lockstep_run(seconds=2.0, commander=None):
    with commander or Commander(until=seconds) as cmd:
        with running(graph(sim_node(mode="lockstep", controller="external", duration=seconds + 0.02))):
            cmd.wait(lambda: any(s.sim_time >= seconds - 1e-9 for s in cmd.status), timeout=120, what="lockstep run")
        at_end = [s for s in cmd.status if abs(s.sim_time - seconds) < 1e-9]
        assert at_end, "no status at the end time"
        assert all(s.watchdog_state == SimStatus.WATCHDOG_OK for s in cmd.status if s.sim_time < seconds)
        return at_end[0].state_hash, [s.state_hash for s in cmd.status if s.sim_time <= seconds]


def test_lockstep_is_deterministic_bit_for_bit():
    h1, seq1 = lockstep_run()
    h2, seq2 = lockstep_run()
    assert h1 == h2
    assert len(set(seq1)) > 50  # the state really moved


def test_lockstep_drops_an_answer_to_an_older_state():
    """A command stamped with the previous state, arriving between the two halves of the current
    answer (a commander's repeat answer, late), is dropped and counted: the run ends in the
    state of the run without it."""
    clean, _ = lockstep_run(1.0, SplitCommander(1.0, stale=False))
    with SplitCommander(1.0, stale=True) as cmd:
        with running(graph(sim_node(mode="lockstep", controller="external", duration=1.02))):
            cmd.wait(lambda: any(s.sim_time >= 1.0 - 1e-9 for s in cmd.status), timeout=120, what="lockstep run")
        end = next(s for s in cmd.status if abs(s.sim_time - 1.0) < 1e-9)
    assert end.state_hash == clean
    assert end.late_commands == 49  # one per tick after the first, up to t = 1 s


def test_watchdog_rejections_and_reset_through_topics():
    with Recorder() as rec:
        pub = rec.node.create_publisher(JointCommand, "/joint_command", qos.CONTROL)
        client = rec.node.create_client(Reset, "/sim/reset")
        with running(graph(sim_node(mode="realtime", controller="external", realtime_factor=2.0))):
            rec.wait(lambda: pub.get_subscription_count() > 0, what="sim subscription")
            names = list(ROBOT.leg_joint_names)
            good = ROBOT.default_positions[:12].tolist()
            bad = [
                JointCommand(joint_names=names, position=[float("nan")] * 12),
                JointCommand(joint_names=["nope"], position=[0.0]),
                JointCommand(joint_names=names, position=good[:5]),
            ]
            for m in bad:
                pub.publish(m)
            rec.wait(
                lambda: (
                    rec.status
                    and rec.status[-1].rejected_non_finite == 1
                    and rec.status[-1].rejected_unknown_joint == 1
                    and rec.status[-1].rejected_length_mismatch == 1
                ),
                what="rejection counters",
            )
            pub.publish(JointCommand(joint_names=names, position=good))
            rec.wait(lambda: rec.status[-1].command_age >= 0.0, what="command accepted")
            t_accept = next(s.sim_time - s.command_age for s in rec.status if s.command_age >= 0.0)
            # no further commands: stale after 0.1 s of sim time -> damping
            rec.wait(lambda: rec.status[-1].watchdog_state == SimStatus.WATCHDOG_DAMPING, what="damping mode")
            t_stale = rec.status[-1].sim_time
            pub.publish(JointCommand(joint_names=names, position=good))
            rec.wait(lambda: rec.status[-1].watchdog_state == SimStatus.WATCHDOG_RECOVERING, what="recovery ramp")
            # damping within the 0.1 s watchdog (+ status sampling at the 0.02 s control period)
            first_damping = next(s.sim_time for s in rec.status if s.watchdog_state == SimStatus.WATCHDOG_DAMPING)
            assert first_damping - t_accept <= 0.1 + 0.02 + 1e-9
            assert t_stale >= first_damping
            assert client.wait_for_service(timeout_sec=10)
            with rec.lock:
                future = client.call_async(Reset.Request(clear_fault=True))
            rec.wait(lambda: future.done(), what="reset response")
            assert future.result().success and future.result().episode_id == 2
            rec.wait(lambda: rec.status[-1].episode_id == 2, what="episode 2 on /sim/status")


class LegsOnly(Recorder):
    """Answers only the leg joints: half of a lockstep graph."""

    def __init__(self):
        super().__init__()
        self.pub = self.node.create_publisher(JointCommand, "/joint_command", qos.CONTROL)
        self.node.create_subscription(JointState, "/joint_states", self.answer, qos.CONTROL)
        self.upper_too = False

    def answer(self, js: JointState):
        names = list(ROBOT.joint_names) if self.upper_too else list(ROBOT.leg_joint_names)
        q = ROBOT.default_positions if self.upper_too else ROBOT.default_positions[ROBOT.leg_indices]
        self.pub.publish(JointCommand(header=js.header, joint_names=names, position=q.tolist()))


def test_lockstep_waits_at_t0_until_every_group_has_answered():
    with LegsOnly() as cmd:
        with running(graph(sim_node(mode="lockstep", controller="external", lockstep_timeout=0.05))):
            # the sim repeats its t=0 state for late joiners: three repeats = well past the timeout
            cmd.wait(lambda: len(cmd.js) >= 4, timeout=60, what="repeated t=0 states")
            assert {s.sim_time for s in cmd.status} == {0.0}, "the sim stepped before the upper body answered"
            cmd.upper_too = True
            cmd.wait(lambda: cmd.status and cmd.status[-1].sim_time >= 0.5, timeout=60, what="stepping")


def test_a_lockstep_start_that_never_completes_fails_naming_the_joints():
    """Nobody commands the sim: instead of waiting at t = 0 forever, the start fails within its
    bound, and the launcher exits non-zero with the sim's reason."""
    import time

    from top_bringup.launcher import Launcher

    lines: list[str] = []
    launcher = Launcher(graph(sim_node(mode="lockstep", controller="external", start_timeout=2.0)), log=lines.append)
    t0 = time.monotonic()
    code = launcher.run()
    text = "\n".join(lines)
    assert code != 0 and time.monotonic() - t0 < 45.0, text
    assert "the lockstep run never started" in text and "sim_bridge" in text, text


def test_realtime_answer_latency_counts_only_complete_answers():
    """SimStatus.answer_latency: -1 while a state is answered for the legs alone; once every
    joint is answered, the wall time from the state to the completing command (under a period)."""
    with LegsOnly() as cmd:
        with running(graph(sim_node(mode="realtime", controller="external"))):
            cmd.wait(lambda: len(cmd.status) >= 20, timeout=60, what="realtime statuses")
            half = list(cmd.status)
            cmd.upper_too = True
            n = len(cmd.status)
            cmd.wait(
                lambda: sum(0.0 <= s.answer_latency < 0.02 for s in list(cmd.status)[n:]) >= 10,
                timeout=60,
                what="complete answers measured",
            )
    assert all(s.answer_latency == -1.0 for s in half)
