"""Graph-mode evaluation (`top eval --graph`): each clip runs through the real node graph
(sim_bridge in lockstep at 2 ms physics, bag_player, [motion_encoder], time_optimizer,
upper_body_tracker, lower_body_policy) and the episode log is rebuilt from the topics, so the
same metrics can be compared with the fast in-process mode on a subset of clips.
"""

from __future__ import annotations

import collections
import os
import shutil
import tempfile
import time

import mujoco
import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from top_bringup.graph import CONTROL_NODES
from top_core.robots import get_robot
from top_msgs.msg import JointCommand, MotionFrame, MotionTarget, SimStatus, StabilityState
from top_policies.evaluation.metrics import EpisodeLog
from top_policies.evaluation.recorder import SETTLE_TICKS, EpisodeRecorder
from top_policies.evaluation.runner import ControllerSpec
from top_ros import qos
from top_ros.conversions import stamp_to_ns
from top_ros.probe import Probe
from top_sim_bridge.config import SimConfig
from top_sim_bridge.simulator import Simulator


class _Collector:
    """Records every topic the episode log is rebuilt from.

    The bag player waits for one more subscriber on /reference/motion: this collector, which
    subscribes there only once it has heard the sim (its repeated t=0 state) and matched every
    commander, so that no tick of the episode is lost to discovery on a loaded machine.
    """

    def __init__(self):
        self._probe = Probe("graph_eval")
        self.node = self._probe.node
        with self._probe.lock:  # no callback runs while the subscriptions are made
            self._subscribe()

    def _subscribe(self) -> None:
        self.js, self.target, self.stab, self.legs, self.gt, self.status, self.imu = {}, {}, {}, {}, {}, [], {}
        self._leg_names = set(get_robot().leg_joint_names)
        n, c = self.node, qos.OBSERVE
        n.create_subscription(
            JointState, "/joint_states", lambda m: self.js.__setitem__(stamp_to_ns(m.header.stamp), m), c
        )
        n.create_subscription(Imu, "/imu", lambda m: self.imu.__setitem__(stamp_to_ns(m.header.stamp), m), c)
        self.target_sub = n.create_subscription(
            MotionTarget, "/top/target", lambda m: self.target.__setitem__(stamp_to_ns(m.header.stamp), m), c
        )
        n.create_subscription(
            StabilityState, "/sim/stability", lambda m: self.stab.__setitem__(stamp_to_ns(m.header.stamp), m), c
        )
        n.create_subscription(
            Odometry, "/sim/ground_truth", lambda m: self.gt.__setitem__(stamp_to_ns(m.header.stamp), m), c
        )
        n.create_subscription(SimStatus, "/sim/status", self.status.append, c)
        self.cmd_sub = n.create_subscription(JointCommand, "/joint_command", self._cmd, c)

    @property
    def lock(self):
        """Held while a callback runs: take it to read the dicts while the graph runs."""
        return self._probe.lock

    def heard_everything(self) -> bool:
        return (
            bool(self.js)
            and bool(self.imu)
            and bool(self.gt)
            and bool(self.stab)
            and bool(self.status)
            and self.target_sub.get_publisher_count() >= 1
            and self.cmd_sub.get_publisher_count() >= 2
        )

    def join_reference(self) -> None:
        """Count as a subscriber of /reference/motion (the bag player starts on it)."""
        with self._probe.lock:
            self.node.create_subscription(MotionFrame, "/reference/motion", lambda _: None, qos.REFERENCE)

    def _cmd(self, m: JointCommand) -> None:
        # /joint_command carries both commanders' messages: the lower body's names the legs
        if m.joint_names and set(m.joint_names) <= self._leg_names:
            self.legs[stamp_to_ns(m.header.stamp)] = m

    def close(self):
        self._probe.close()


# one process for the nodes of a control tick (a `process:` group, see graph.NodeSpec)
CONTROL_CHAIN = {n: "control_chain" for n in CONTROL_NODES}


def control_graph(spec: ControllerSpec, bag: str, record: str | None = None, processes: dict | None = None):
    from top_bringup.controllers import node_parameters
    from top_bringup.graph import GraphSpec, NodeSpec

    params = node_parameters(spec)
    latent = params["time_optimizer"]["use_latent"]
    nodes = [
        NodeSpec(
            "sim_bridge", "sim_bridge", use_sim_time=False, parameters={"mode": "lockstep", "controller": "external"}
        ),
        # its reader (time_optimizer or motion_encoder), the collector and the recorder
        NodeSpec("bag_player", "bag_player", parameters={"bag": bag, "wait_for_subscribers": 2 + bool(record)}),
        # the margin covers what a tick can look at: the re-timers' and TOP's guide look-ahead
        # (0.3 s) plus a chunk's advance at full speed (10 ticks of 0.02 s)
        NodeSpec(
            "time_optimizer",
            "time_optimizer",
            parameters={**params["time_optimizer"], "wait_for_reference": True, "reference_margin": 1.0},
        ),
        NodeSpec("upper_body_tracker", "upper_body_tracker"),
        NodeSpec("lower_body_policy", "lower_body_policy", parameters=params["lower_body_policy"]),
    ]
    if latent:
        nodes.append(NodeSpec("motion_encoder", "motion_encoder", parameters={"model_dir": spec.encoder_dir}))
    if record:
        nodes.append(
            NodeSpec(
                "bag_recorder",
                "bag_recorder",
                required=False,
                parameters={
                    "topics": [
                        "/reference/motion",
                        "/top/target",
                        "/joint_states",
                        "/imu",
                        "/sim/status",
                        "/sim/stability",
                    ],
                    "output": record,
                },
            )
        )
    if processes:
        nodes = [NodeSpec(**{**n.__dict__, "process": processes.get(n.name, "")}) for n in nodes]
    return GraphSpec(name="graph_eval", nodes=tuple(nodes), ready_timeout=60.0, grace_period=3.0)


POLICY_PERIOD = 0.02  # s: the period the committed networks (TOP, lower body) were trained at


def with_control_period(graph, control_period: float):
    """``graph`` ticking every ``control_period`` s (0.01: the paper's 100 Hz): the sim, the time
    optimizer and the upper-body tracker at that period; the networks trained at POLICY_PERIOD
    run at it, every POLICY_PERIOD / control_period ticks, their output held in between."""
    from top_bringup.graph import GraphSpec, NodeSpec

    if control_period == POLICY_PERIOD:
        return graph
    period = {"control_period": control_period}
    extra = {
        "sim_bridge": period,
        "time_optimizer": {**period, "policy_period": POLICY_PERIOD},
        "lower_body_policy": {**period, "policy_period": POLICY_PERIOD},
    }
    nodes = tuple(
        NodeSpec(**{**n.__dict__, "parameters": {**n.parameters, **extra.get(n.name, {})}}) for n in graph.nodes
    )
    return GraphSpec(**{**graph.__dict__, "nodes": nodes})


STALL_TIMEOUT = 60.0  # wall s without a new tick (at start-up or later) before the run fails


def _check_progress(launcher, clip, lines, newest_ns: int, since: float, what: str) -> None:
    """Raise, naming the node, when a node of the graph has exited or nothing has moved for
    STALL_TIMEOUT s (a start-up that cannot complete must fail, never hang)."""
    dead = launcher.exited()
    if dead:
        raise RuntimeError(
            f"graph evaluation of {clip.source_id}: node(s) {dead} exited ({what}); last node "
            "output:\n" + "\n".join(lines)
        )
    if time.monotonic() - since > STALL_TIMEOUT:
        raise TimeoutError(
            f"graph evaluation of {clip.source_id}: {what} for {STALL_TIMEOUT:.0f} s (newest tick at "
            f"{newest_ns * 1e-9:.2f} s of sim time); last node output:\n" + "\n".join(lines)
        )


class EpisodeOutcome:
    """Where a graph episode ends and whether it fell, decided by sim time alone, as the fast
    evaluator decides it: the episode ends SETTLE_TICKS ticks after the first target that says
    the motion is complete, or at the first state at or past ``max_time``; a fall counts only
    up to that end.

    The collector hears /top/target and /sim/status on separate subscriptions, in an order set
    by the machine's load, and the lockstep graph runs on past the end until it is stopped. A
    fall status at sim time t is therefore decided only once every target that could end the
    episode before t has been heard; the end is declared only once the statuses up to it have
    arrived (a late fall status would flip the result).
    """

    def __init__(self, max_time: float):
        self.max_time = max_time
        self.complete_at: float | None = None
        self.fell_at: float | None = None
        self.end_t: float | None = None

    def _end(self, targets: dict[int, bool]) -> float | None:
        """The episode's end from the targets heard so far (None while it is not yet known)."""
        settle, complete_at = 0, None
        for ns in sorted(targets):
            t = ns * 1e-9
            if t >= self.max_time - 1e-9:
                return t  # the fast evaluator's last tick: the first state at or past max_time
            if targets[ns]:
                complete_at = complete_at if complete_at is not None else t + 0.02
                settle += 1
                if settle == SETTLE_TICKS:
                    self.complete_at = complete_at
                    return t + 0.02
        self.complete_at = complete_at
        return None

    def update(self, targets: dict[int, bool], statuses: list[tuple[float, bool]]) -> bool:
        """``targets``: stamp (ns) -> motion_complete of every target heard; ``statuses``:
        (sim_time, fallen) of every status heard. True once the outcome is decided."""
        self.end_t = self._end(targets)
        heard_to = max(targets) * 1e-9 + 0.02 if targets else -1.0  # the newest state a target answers
        falls = sorted(t for t, fallen in statuses if fallen and (self.end_t is None or t <= self.end_t + 1e-9))
        if falls and (self.end_t is not None or falls[0] <= heard_to + 1e-9):
            self.fell_at = falls[0]  # every target that could have ended the episode first was heard
            return True
        if self.end_t is not None and statuses and max(t for t, _ in statuses) >= self.end_t - 1e-9:
            return True
        return False


def run_clip_graph(
    spec: ControllerSpec,
    clip,
    max_time: float = 200.0,
    timeout: float = 900.0,
    record: str | None = None,
    video: str | None = None,
    processes: dict | None = None,
) -> EpisodeLog:
    from top_bringup.launcher import Launcher
    from top_motion.bag import write_clips

    tmp = tempfile.mkdtemp(prefix="top_graph_eval_")
    bag = os.path.join(tmp, "clip")
    write_clips(bag, [clip], dataset={"purpose": "graph-mode evaluation of one clip"})
    col = _Collector()
    lines: collections.deque[str] = collections.deque(maxlen=30)  # node output, for the error messages
    # NOTE: the video is rendered after the run from the recorded states (a kinematic replay), not
    # by the sim during it, so software-Mesa rendering (~0.1 s a frame) stays out of the lockstep
    # loop. Concurrent graph evaluations need their own ROS_DOMAIN_ID.
    launcher = Launcher(control_graph(spec, bag, record, processes), log=lines.append)
    n_frames = clip.positions.shape[0]
    complete_at, fell_at = None, None
    try:
        launcher.start()
        launcher.wait_ready()
        deadline = time.monotonic() + timeout
        waiting_since = time.monotonic()
        while not col.heard_everything():
            _check_progress(
                launcher,
                clip,
                lines,
                0,
                waiting_since,
                "the collector has not heard the sim and matched every commander",
            )
            time.sleep(0.05)
        col.join_reference()
        outcome = EpisodeOutcome(max_time)
        newest, moved = -1, time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(0.05)
            with col.lock:  # one consistent snapshot: no callback runs while the lock is held
                targets = {ns: m.motion_complete for ns, m in col.target.items()}
                statuses = [(st.sim_time, st.fallen) for st in col.status]
            if targets and max(targets) > newest:
                newest, moved = max(targets), time.monotonic()
            _check_progress(launcher, clip, lines, max(newest, 0), moved, "no new /top/target tick")
            if outcome.update(targets, statuses):
                complete_at, fell_at = outcome.complete_at, outcome.fell_at
                break
        else:
            newest = max(col.target, default=None)
            raise TimeoutError(
                f"graph evaluation of {clip.source_id}: no completion, fall or max_time within "
                f"{timeout} s (newest target at {None if newest is None else newest * 1e-9} s); "
                "last node output:\n" + "\n".join(lines)
            )
        _drain(col)
    finally:
        launcher.stop()
        col.close()
        shutil.rmtree(tmp, ignore_errors=True)
    timeouts = max((st.lockstep_timeouts for st in col.status), default=0)
    if timeouts:
        raise RuntimeError(
            f"graph evaluation of {clip.source_id}: the sim stepped {timeouts} tick(s) on its lockstep_timeout, "
            "without every awaited command, so the run depends on the machine's load; no metrics are given "
            "(raise sim_bridge.lockstep_timeout or lower the load). Last node output:\n" + "\n".join(lines)
        )
    log = _episode(spec, clip, col, n_frames, complete_at, fell_at, max_time)
    if video and col.js:
        try:
            render_replay(col, video)
        except OSError as e:  # the run's metrics and bags stand without its video
            print(f"[graph_eval] video {video} not written: {e}", flush=True)
    if not log.t:
        raise RuntimeError(
            f"graph evaluation of {clip.source_id}: {len(col.target)} targets, {len(col.js)} states and "
            f"{len(col.legs)} leg commands recorded but no complete tick; last node output:\n" + "\n".join(lines)
        )
    return log


def render_replay(col: _Collector, path: str, fps: float = 10.0) -> str:
    """Offscreen MP4 of a recorded run: joint states and ground-truth base poses replayed
    kinematically at ``fps`` frames per sim second, rendered in a child process
    (``top_sim_bridge.render.render_poses_in_subprocess``)."""
    from top_sim_bridge.render import render_poses_in_subprocess

    rm = Simulator(SimConfig()).robot_model
    names = list(get_robot().joint_names)
    base = rm.default_qpos()
    times, rows = [], []
    for ns in sorted(col.js):
        gt = col.gt.get(ns)
        if gt is None:
            continue
        js = col.js[ns]
        p, o = gt.pose.pose.position, gt.pose.pose.orientation
        q = base.copy()
        q[0:3] = (p.x, p.y, p.z)
        q[3:7] = (o.w, o.x, o.y, o.z)
        q[rm.qpos_idx] = [js.position[js.name.index(n)] for n in names]
        times.append(ns * 1e-9)
        rows.append(q)
    if not rows:
        return ""
    return render_poses_in_subprocess(np.array(times), np.array(rows), path, fps=fps)


TICK_NS = 20_000_000  # the control period in /clock nanoseconds


def _missing(col: _Collector, ns: int) -> list[tuple[str, int]]:
    """(topic, stamp) of what the episode row of the target at ``ns`` needs and the collector
    has not heard: the sim's answer (state and ground truth one tick later) and the leg command."""
    nxt = ns + TICK_NS
    needs = (
        ("/joint_states", col.js, nxt),
        ("/sim/ground_truth", col.gt, nxt),
        ("/joint_command (legs)", col.legs, ns),
    )
    return [(topic, at) for topic, heard, at in needs if at not in heard]


def _drain(col: _Collector, timeout: float = 10.0) -> None:
    """Before the graph is stopped: wait until the collector holds what every answered tick
    needs (a starved collector receives late; once the publishers are gone, what it has not
    received is lost)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with col.lock:
            stamps = sorted(col.target)[:-1]  # the newest target's answer may not exist yet
            complete = not any(_missing(col, ns) for ns in stamps)
        if complete:
            return
        time.sleep(0.05)


def _lost(clip, topic: str, ns: int) -> str:
    return (
        f"graph evaluation of {clip.source_id}: the collector lost {topic} at sim time {ns * 1e-9:.2f} s while "
        "later ticks arrived; the episode would be rebuilt from a subset of its ticks, so no metrics are given"
    )


def _episode(spec, clip, col: _Collector, n_frames: int, complete_at, fell_at, max_time: float = 200.0) -> EpisodeLog:
    robot = get_robot()
    kin = Simulator(SimConfig())  # free-base kinematics of the measured state
    names = list(robot.joint_names)
    rec = EpisodeRecorder(robot, clip.source_id, n_frames, 0.02, kin.robot_model.default_qpos()[0:3])
    # one row per control tick that the sim answered: the state after the command of stamp t
    stamps = sorted(col.target)
    answered = [ns for ns in stamps if ns + TICK_NS in col.js]
    last_answered = answered[-1] if answered else -1
    for i, ns in enumerate(stamps):
        if ns * 1e-9 >= max_time - 1e-9:
            break  # the fast evaluator ticks while sim time < max_time
        nxt = ns + TICK_NS
        if i and ns - stamps[i - 1] != TICK_NS:
            raise RuntimeError(_lost(clip, "/top/target", stamps[i - 1] + TICK_NS))
        gap = _missing(col, ns)
        if gap:
            if ns < last_answered:  # later ticks were heard: this one was lost, not unfinished
                raise RuntimeError(_lost(clip, *gap[0]))
            break  # the graph stopped before the sim answered this tick
        js, tg, gt, lc = col.js[nxt], col.target[ns], col.gt[nxt], col.legs[ns]
        q = np.array([js.position[js.name.index(n)] for n in names])
        p, o = gt.pose.pose.position, gt.pose.pose.orientation
        quat = np.array([o.w, o.x, o.y, o.z])
        d = kin.data
        d.qpos[0:3] = (p.x, p.y, p.z)
        d.qpos[3:7] = quat
        d.qpos[kin.robot_model.qpos_idx] = q
        mujoco.mj_kinematics(kin.model, d)
        tq = np.array([tg.position[list(tg.joint_names).index(n)] for n in robot.upper_joint_names])
        st = col.stab.get(nxt)
        rec.record(
            nxt * 1e-9,
            q,
            tq,
            np.array([lc.position[list(lc.joint_names).index(n)] for n in robot.leg_joint_names]),
            d.site_xpos[kin.robot_model.hand_sites].copy(),
            d.site_xmat[kin.robot_model.hand_sites].reshape(2, 3, 3).copy(),
            quat,
            st.zml_distance if st is not None and st.zmp_valid else float("nan"),
            bool(st.zmp_inside) if st is not None else False,
            tg.applied_dt,
        )
        # the episode ends where the fast evaluator's does: at the fall, or SETTLE_TICKS ticks past
        # the last frame (the collector keeps hearing ticks until the graph is stopped, a number
        # that depends on the machine's timing, not on the run)
        if fell_at is not None and nxt * 1e-9 >= fell_at - 1e-9:
            rec.fell(fell_at)
            break
        if tg.motion_complete and rec.motion_complete(nxt * 1e-9):
            break
    log = rec.log
    log.fell_at = fell_at
    log.complete_at = complete_at
    log.completed = complete_at is not None and fell_at is None
    return log
