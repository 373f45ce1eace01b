"""sim_bridge: the simulated G1, exposed exactly as a robot driver would expose a real one.

Publishes /joint_states, /imu (what a real robot has), /sim/ground_truth and /sim/stability
(metrics and tests only), /sim/status and /clock. Takes /joint_command, merged by joint name.
Services: /sim/reset, /sim/push. All conversion here; physics and safety in Simulator.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from top_core.config import from_dict
from top_msgs.msg import JointCommand, SimStatus, StabilityState
from top_msgs.srv import Push, Reset
from top_ros import qos
from top_ros.conversions import seconds_to_ns, seconds_to_stamp, stamp_to_ns
from top_ros.node import TopNode, run
from top_ros.params import declare, param
from top_sim_bridge.config import SimConfig
from top_sim_bridge.pacing import DeadlineClock
from top_sim_bridge.simulator import Simulator

GROUPS = ("legs", "upper")


@dataclass(frozen=True)
class SimBridgeParams:
    mode: str = param(
        "lockstep",
        "lockstep: advance when commands answer the latest state; realtime: wall-clock paced",
        choices=("lockstep", "realtime"),
    )
    controller: str = param(
        "external",
        "external: follow /joint_command; hold: PD to the default pose, commands ignored",
        choices=("external", "hold"),
    )
    timestep: float = param(0.002, "physics step (s)", 0.0005, 0.01)
    control_period: float = param(0.02, "state out / command in period (s)", 0.002, 0.1)
    watchdog_timeout: float = param(0.1, "sim-time age after which a joint's command is stale (s)", 0.0, 10.0)
    stale_mode: str = param("damping", "what stale joints do", choices=("damping", "hold"))
    damping_kd: float = param(4.0, "damping-mode kd (N m s/rad)", 0.0, 100.0)
    recovery_time: float = param(0.5, "ramp back from the safe law when commands resume (s)", 0.0, 10.0)
    payload_kg: float = param(0.0, "extra mass at each hand (kg)", 0.0, 10.0)
    lockstep_wait_for: tuple = param(
        ("legs", "upper"), "joint groups whose commands the lockstep waits for (empty: free-run)"
    )
    lockstep_timeout: float = param(
        30.0,
        "wall seconds to wait for commands before stepping anyway (after the whole graph has answered "
        "once): a dead commander's bound; a tick stepped on it breaks reproducibility and is counted "
        "in /sim/status lockstep_timeouts",
        0.01,
        600.0,
    )
    start_timeout: float = param(
        60.0,
        "lockstep: fail (exit 1, naming the joints) when the graph has not answered "
        "the first state within this many wall seconds (0: wait forever)",
        0.0,
        86400.0,
    )
    realtime_factor: float = param(1.0, "realtime pacing: sim seconds per wall second", 0.01, 100.0)
    duration: float = param(0.0, "sim seconds to run, then exit (0: forever)", 0.0, 1e6)
    friction_range: tuple = param((1.0, 1.0), "domain randomisation: friction scale range")
    push_interval: float = param(0.0, "random pushes every this many seconds (0: off)", 0.0, 1e3)
    push_velocity: float = param(0.0, "random push magnitude (m/s)", 0.0, 5.0)
    seed: int = param(0, "randomisation seed", 0, 2**31 - 1)
    viewer: bool = param(False, "open MuJoCo's viewer on the simulation (needs a display; never slows the physics)")
    viewer_rate: float = param(30.0, "most viewer updates per wall second", 1.0, 240.0)
    video_path: str = param("", "write an MP4 of the run here (empty: no rendering)")
    video_fps: float = param(10.0, "rendered frames per sim second", 1.0, 60.0)


class SimBridge(TopNode):
    def __init__(self, **kwargs):
        super().__init__("sim_bridge", **kwargs)
        p = self.params = declare(self, SimBridgeParams)
        for g in p.lockstep_wait_for:
            if g not in GROUPS:
                from top_core.errors import ConfigError

                raise ConfigError(f"lockstep_wait_for: unknown group {g!r}; valid: {list(GROUPS)}")
        self.sim = Simulator(
            from_dict(
                SimConfig,
                {
                    "timestep": p.timestep,
                    "control_period": p.control_period,
                    "controller": p.controller,
                    "watchdog_timeout": p.watchdog_timeout,
                    "stale_mode": p.stale_mode,
                    "damping_kd": p.damping_kd,
                    "recovery_time": p.recovery_time,
                    "payload_kg": p.payload_kg,
                    "randomization": {
                        "seed": p.seed,
                        "friction_range": list(p.friction_range),
                        "push_interval": p.push_interval,
                        "push_velocity": p.push_velocity,
                    },
                },
            )
        )
        robot = self.sim.robot
        self.joint_names = list(robot.joint_names)
        required = set()
        if "legs" in p.lockstep_wait_for:
            required |= set(robot.leg_joint_names)
        if "upper" in p.lockstep_wait_for:
            required |= set(robot.upper_joint_names)
        self.required = frozenset(required) if p.controller == "external" else frozenset()
        self.answered: set[str] = set()

        self.pub_clock = self.create_publisher(Clock, "/clock", qos.CLOCK)
        self.pub_js = self.create_publisher(JointState, "/joint_states", qos.CONTROL_OUT)
        self.pub_imu = self.create_publisher(Imu, "/imu", qos.CONTROL_OUT)
        self.pub_gt = self.create_publisher(Odometry, "/sim/ground_truth", qos.CONTROL_OUT)
        self.pub_stab = self.create_publisher(StabilityState, "/sim/stability", qos.CONTROL_OUT)
        self.pub_status = self.create_publisher(SimStatus, "/sim/status", qos.CONTROL_OUT)
        self.create_subscription(JointCommand, "/joint_command", self.on_command, qos.CONTROL)
        self.create_service(Reset, "/sim/reset", self.on_reset)
        self.create_service(Push, "/sim/push", self.on_push)

        self.viewer = None
        if p.viewer:
            from top_sim_bridge.viewer import LiveViewer

            self.viewer = LiveViewer(self.sim.model, self.sim.data, p.viewer_rate, self.sim.robot.base_body)
        self.renderer = None
        if p.video_path:
            from top_sim_bridge.render import VideoRecorder

            self.renderer = VideoRecorder(self.sim, p.video_path, p.video_fps)

        self.done = False
        self.exit_code = 0
        self._state_ns = 0
        self._state_wall = time.monotonic()
        self._graph_answered = False  # every awaited group has answered one state
        self._deadline_misses = 0
        self._lockstep_timeouts = 0  # ticks stepped without every awaited command: not reproducible
        self._early_events = 0  # realtime timer events before the next tick was due (skipped)
        self._late_commands = 0  # answers to an older state, dropped (see _late)
        # wall s from publishing a state's /joint_states to reading the command that completed its
        # answer (-1: not yet): the graph's state-to-command latency, measured where the loop
        # closes; it includes the rest of the sim's own publishing of that state (imu, ground
        # truth, stability, status), before which the sim cannot read a command
        self._state_sent = time.monotonic()
        self._answer_latency = -1.0
        self._previous_answer_latency = -1.0
        self._cmd_ns: dict[str, int] = {}  # realtime, per joint: the stamp of the command applied last
        self._ticks = 0
        self._start_wall = time.monotonic()
        self.publish_state()
        if p.mode == "realtime":
            period = p.control_period / p.realtime_factor
            self._pacing = DeadlineClock(period, time.monotonic() + period)  # the timer first fires a period from now
            self.create_timer(period, self.on_realtime_tick)
        else:
            # Polls for the lockstep timeout, re-publishes a waiting state for late joiners, and
            # free-runs when nothing is awaited.
            self.create_timer(0.0 if not self.required else 0.005, self.on_lockstep_poll)
        self.set_state(f"running ({p.mode}, {p.controller})", ready=True)

    # ------------------------------------------------------------ inputs
    def _late(self, names, ns: int) -> bool:
        """Whether a command stamped ``ns`` answers an older state than the one it would replace.

        Lockstep: only answers to the current state are applied. A commander answers a repeated
        state again (start-up), and such a duplicate can arrive after the sim has stepped on the
        first answer: applied, it would overwrite a newer command with an older one, at a moment
        that depends on the machine's timing. Realtime: a command older than the newest one
        applied to any of its joints arrived out of order and is dropped for the same reason.
        """
        if self.params.mode == "lockstep":
            return ns != self._state_ns
        return any(self._cmd_ns.get(n, -1) > ns for n in names)

    def on_command(self, msg: JointCommand) -> None:
        if self.sim.config.controller == "hold":
            self.reject("/joint_command", "hold_controller", "controller=hold ignores commands")
            return
        ns = stamp_to_ns(msg.header.stamp)
        res, checked = self.sim.check_command(msg.joint_names, msg.position, msg.velocity, msg.kp, msg.kd, msg.effort)
        if not res.accepted:  # a malformed command is rejected and counted, whatever its stamp
            self.reject("/joint_command", res.reason, res.detail)
            return
        if self._late(msg.joint_names, ns):
            self._late_commands += 1
            return
        self.sim.apply_command(checked)
        self.accept()
        if self.params.mode == "realtime":  # lockstep judges lateness by the current state alone
            self._cmd_ns.update(dict.fromkeys(msg.joint_names, ns))
        if ns == self._state_ns:
            self.answered.update(msg.joint_names)
            if self.required and self.required <= self.answered:  # every commanded joint answered
                if self._answer_latency < 0:
                    self._answer_latency = time.monotonic() - self._state_sent
                if self.params.mode == "lockstep":
                    self._graph_answered = True
                    self.advance()

    def on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        response.episode_id = self.sim.reset(clear_fault=request.clear_fault)
        self._cmd_ns = {}  # sim time starts again at 0
        if self.renderer is not None:
            self.renderer.reset()
        response.success = True
        response.message = f"episode {response.episode_id} started in the default standing pose"
        self.publish_state()
        return response

    def on_push(self, request: Push.Request, response: Push.Response) -> Push.Response:
        from top_core.errors import InvalidInputError

        dv = (request.delta_velocity.x, request.delta_velocity.y, request.delta_velocity.z)
        f = (request.force.x, request.force.y, request.force.z)
        try:
            self.sim.push(dv, f, request.duration)
        except InvalidInputError as e:
            response.success, response.message = False, str(e)
            return response
        response.success, response.message = True, f"push applied at t={self.sim.time:.3f} s"
        return response

    # ------------------------------------------------------------ stepping
    def on_lockstep_poll(self) -> None:
        if self.done:
            return
        if not self.required:
            self.advance()
            return
        waited = time.monotonic() - self._state_wall
        # The timeout is for a commander that dies mid-run; before the whole graph has answered once
        # the sim waits at t=0 (a lockstep run starts when its last commander does).
        if self._graph_answered and waited > self.params.lockstep_timeout:
            missing = sorted(self.required - self.answered)
            self.reject(
                "/joint_command",
                "lockstep_timeout",
                f"no command for {len(missing)} joint(s) (e.g. {missing[:3]}) within "
                f"{self.params.lockstep_timeout} s; stepping with the latest commands (watchdog applies); "
                "from here on the run is not reproducible",
            )
            self._lockstep_timeouts += 1
            self.advance()
        elif not self._graph_answered:
            started = time.monotonic() - self._start_wall
            if self.params.start_timeout and started > self.params.start_timeout:
                missing = sorted(self.required - self.answered)
                msg = (
                    f"no /joint_command answered the first state for {len(missing)} joint(s) (e.g. {missing[:3]}) "
                    f"within start_timeout={self.params.start_timeout} s: the lockstep run never started"
                )
                self.get_logger().error(msg)
                self.set_state(f"error: {msg}", ready=False)
                self.exit_code = 1
                self.done = True
            elif waited > 0.5:
                self.publish_state()  # nobody has answered yet: repeat the state for late joiners

    def on_realtime_tick(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        if not self._pacing.due(now):
            self._early_events += 1  # an executor's queued extra event: the tick already ran
            return
        if self._pacing.tick(now):
            self._deadline_misses += 1
        self.advance()

    def advance(self) -> None:
        self.sim.step_control_period()
        self._ticks += 1
        if self.renderer is not None:
            self.renderer.maybe_capture()
        if self.viewer is not None:
            self.viewer.maybe_sync(time.monotonic())
        self.answered = set()
        self._previous_answer_latency, self._answer_latency = self._answer_latency, -1.0
        self.publish_state()
        if self.params.duration > 0 and self.sim.time >= self.params.duration - 1e-9:
            self.finish()

    def destroy_node(self) -> None:
        # Stopped from outside (Ctrl-C, the launcher): the video still gets written.
        self._close_video()
        if self.viewer is not None:
            closed = self.viewer.close()
            self.get_logger().info(
                f"viewer: {self.viewer.syncs} updates over {self._ticks} ticks"
                + ("" if closed else "; its window thread did not end within 5 s")
            )
            self.viewer = None
        super().destroy_node()

    def _close_video(self) -> None:
        if self.renderer is not None:
            path = self.renderer.close()
            self.renderer = None
            if path:
                self.get_logger().info(f"video written to {path}")

    def finish(self) -> None:
        self._close_video()
        self.get_logger().info(
            f"done: {self.sim.time:.2f} s sim time, episode {self.sim.episode_id}, fallen={self.sim.fallen}, "
            f"rejected={self.messages_rejected}, deadline misses={self._deadline_misses}/{self._ticks}, "
            f"late commands dropped={self._late_commands}, early timer events skipped={self._early_events}"
        )
        self.set_state("done", ready=True)
        self.done = True

    # ------------------------------------------------------------ outputs
    def publish_state(self) -> None:
        """The new state's messages, all built first and then published back to back: from the
        /joint_states message on, the sim is free to read the answers within about a publish
        call's time instead of after computing its stability messages (about 1 ms)."""
        sim = self.sim
        s = sim.state()
        self._state_ns = seconds_to_ns(s.time)
        self._state_wall = time.monotonic()
        stamp = seconds_to_stamp(s.time)

        js = JointState()
        js.header.stamp = stamp
        js.header.frame_id = self.sim.robot.base_body
        js.name = self.joint_names
        js.position = s.q.tolist()
        js.velocity = s.dq.tolist()
        js.effort = s.tau.tolist()

        imu = Imu()
        imu.header.stamp = stamp
        imu.header.frame_id = self.sim.robot.imu_site
        w, x, y, z = s.base_quat
        imu.orientation.w, imu.orientation.x, imu.orientation.y, imu.orientation.z = map(float, (w, x, y, z))
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = map(float, s.base_ang_vel)
        imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = map(float, s.base_lin_acc)

        gt = Odometry()
        gt.header.stamp = stamp
        gt.header.frame_id = "world"
        gt.child_frame_id = self.sim.robot.base_body
        pp = gt.pose.pose
        pp.position.x, pp.position.y, pp.position.z = map(float, s.base_pos)
        pp.orientation.w, pp.orientation.x, pp.orientation.y, pp.orientation.z = map(float, s.base_quat)
        tw = gt.twist.twist
        tw.linear.x, tw.linear.y, tw.linear.z = map(float, s.base_lin_vel)
        tw.angular.x, tw.angular.y, tw.angular.z = map(float, s.base_ang_vel_world)
        stab, status = self._stability_msg(stamp), self._status_msg(stamp)

        self.pub_clock.publish(Clock(clock=stamp))
        self.pub_js.publish(js)
        self._state_sent = time.monotonic()  # the answer latency runs from here (see _answer_latency)
        self.pub_imu.publish(imu)
        self.pub_gt.publish(gt)
        self.pub_stab.publish(stab)
        self.pub_status.publish(status)

    def _stability_msg(self, stamp) -> StabilityState:
        from geometry_msgs.msg import Point

        m = self.sim.stability()
        msg = StabilityState()
        msg.header.stamp = stamp
        msg.header.frame_id = "world"
        msg.com.x, msg.com.y, msg.com.z = map(float, m.com)
        msg.com_projection.x, msg.com_projection.y, msg.com_projection.z = map(float, m.com_projection)
        zmp = np.nan_to_num(m.zmp, nan=0.0)
        msg.zmp.x, msg.zmp.y, msg.zmp.z = map(float, zmp)
        msg.zmp_valid = m.zmp_valid
        msg.support_polygon = [Point(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in m.support_polygon]
        msg.zml_distance = float(m.zml_distance) if m.zmp_valid else float("nan")
        msg.zmp_inside = m.zmp_inside
        msg.com_margin = float(m.com_margin) if np.isfinite(m.com_margin) else float("-inf")
        msg.left_foot_force.x, msg.left_foot_force.y, msg.left_foot_force.z = map(float, m.left_force)
        msg.right_foot_force.x, msg.right_foot_force.y, msg.right_foot_force.z = map(float, m.right_force)
        msg.left_contacts = m.left_contacts
        msg.right_contacts = m.right_contacts
        return msg

    def _status_msg(self, stamp) -> SimStatus:
        sim = self.sim
        c = sim.counters
        msg = SimStatus()
        msg.header.stamp = stamp
        msg.mode = self.params.mode
        msg.controller = sim.config.controller
        msg.episode_id = sim.episode_id
        msg.sim_time = sim.time
        msg.physics_steps = sim.physics_steps
        msg.fallen = sim.fallen
        msg.fall_reason = sim.fall_reason
        msg.watchdog_state = sim.watchdog_state()
        msg.command_age = sim.command_age()
        msg.rejected_non_finite = c["non_finite"]
        msg.rejected_unknown_joint = c["unknown_joint"]
        msg.rejected_length_mismatch = c["length_mismatch"]
        msg.rejected_out_of_range = c["out_of_range"]
        msg.clamped_targets = c["clamped"]
        msg.mujoco_warnings = sim.mujoco_warnings()
        msg.control_ticks = self._ticks
        msg.deadline_misses = self._deadline_misses
        msg.lockstep_timeouts = self._lockstep_timeouts
        msg.late_commands = self._late_commands
        msg.answer_latency = self._previous_answer_latency
        msg.fault = sim.fault
        msg.fault_reason = sim.fault_reason
        msg.state_hash = sim.state_hash()[:16]
        return msg


def main(args=None) -> None:
    raise SystemExit(run(SimBridge, args))


if __name__ == "__main__":
    main()
