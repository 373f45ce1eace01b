"""bag_player: replays a motion bag on /reference/motion against sim time or wall time.

The node clock decides (``use_sim_time``: /clock in a lockstep graph, wall time otherwise).
Frames go out ``lead_time`` clock seconds ahead of the playhead, at most
``max_frames_per_tick`` per 10 ms tick, so that the downstream buffer stays fed and never
receives the whole bag at once. ``last_frame`` flags each clip's end; after the last frame of
the bag the node's state becomes ``end_of_bag`` (NodeStatus), then it idles, loops, or exits.
The schedule is top_motion.playback; bag reading is top_motion.bag.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from std_msgs.msg import String

from top_core.errors import BagError, ConfigError
from top_core.robots import get_robot
from top_motion.bag import MOTION_TOPIC, Frame, MotionBag
from top_motion.playback import Playback, PlaybackConfig
from top_msgs.msg import MotionFrame
from top_ros import qos
from top_ros.conversions import motion_frame_msg, ns_to_stamp
from top_ros.node import TopNode, run
from top_ros.params import declare, param

TICK = 0.01  # s of wall time between schedule checks


@dataclass(frozen=True)
class BagPlayerParams:
    bag: str = param("", "motion bag folder to play (required)")
    bag_topic: str = param(MOTION_TOPIC, "topic of the frames inside the bag")
    topic: str = param(MOTION_TOPIC, "topic the frames are published on")
    clip_info_topic: str = param("/reference/clip_info", "JSON metadata of each clip as it starts ('' = off)")
    rate: float = param(1.0, "playback speed: source seconds per clock second", 0.01, 100.0)
    lead_time: float = param(2.0, "publish frames this many clock seconds ahead of the playhead", 0.0, 60.0)
    start_offset: float = param(0.0, "seconds of the bag skipped at the start", 0.0, 1e6)
    loop: bool = param(False, "after the last frame start again at start_offset")
    max_frames_per_tick: int = param(50, "most frames published per 10 ms tick", 1, 100000)
    wait_for_subscribers: int = param(1, "start when this many subscribers match the output topic", 0, 1000)
    wait_timeout: float = param(
        60.0,
        "fail (exit 1, naming the topic) when the subscribers have not matched within "
        "this many wall seconds (0: wait forever)",
        0.0,
        86400.0,
    )
    exit_at_end: bool = param(False, "exit once the bag has been played (when not looping)")


class BagPlayer(TopNode):
    def __init__(self, **kwargs):
        super().__init__("bag_player", **kwargs)
        p = self.params = declare(self, BagPlayerParams)
        if not p.bag:
            raise ConfigError("parameter bag is empty: give the motion bag folder to play (bag:=bags/eval_M)")
        robot = get_robot()
        self.bag = MotionBag(p.bag, p.bag_topic, expected_joints=robot.upper_joint_names)
        duration = (self.bag.end_ns - self.bag.start_ns) * 1e-9
        if p.start_offset >= duration:
            raise ConfigError(f"start_offset={p.start_offset} s is past the end of bag {p.bag} ({duration:.2f} s)")
        self.clip_info = {i["source_id"]: i for i in self.bag.clip_infos()}
        self.playback = Playback(
            lambda start: self.bag.frames(start),
            self.bag.start_ns,
            PlaybackConfig(
                rate=p.rate,
                lead_time=p.lead_time,
                start_offset=p.start_offset,
                loop=p.loop,
                max_burst=p.max_frames_per_tick,
            ),
        )
        self.pub = self.create_publisher(MotionFrame, p.topic, qos.REFERENCE)
        self.pub_info = self.create_publisher(String, p.clip_info_topic, qos.REFERENCE) if p.clip_info_topic else None
        self.done = False
        self.exit_code = 0
        self.ended = False
        self._last_ns: int | None = None
        self._loops_seen = 0
        self._wait_start = time.monotonic()
        # NOTE: the tick runs on a steady clock: a sim-time timer would only fire when the sim
        # advances, and a lockstep sim only advances once it has references.
        self.create_timer(TICK, self.on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"playing {p.bag} ({self.bag.frame_count} frames, {duration:.1f} s, {len(self.clip_info)} clips) on "
            f"{p.topic} at rate {p.rate}, lead {p.lead_time} s, {'sim' if self._sim_time() else 'wall'} time"
        )
        self.set_state("waiting for subscribers" if p.wait_for_subscribers else "playing", ready=True)

    def _sim_time(self) -> bool:
        return bool(self.get_parameter("use_sim_time").value)

    def on_tick(self) -> None:
        if self.done or self.ended and not self.params.loop:
            return
        if self._last_ns is None:
            matched = self.pub.get_subscription_count()
            if matched < self.params.wait_for_subscribers:
                waited = time.monotonic() - self._wait_start
                if self.params.wait_timeout and waited > self.params.wait_timeout:
                    msg = (
                        f"{self.params.topic} has {matched} of the {self.params.wait_for_subscribers} subscribers "
                        f"it waits for after {waited:.0f} s: never started (is a reader of {self.params.topic} "
                        f"missing or stuck?)"
                    )
                    self.get_logger().error(msg)
                    self.set_state(f"error: {msg}", ready=False)
                    self.exit_code = 1
                    self.done = True
                return
            self._last_ns = self.get_clock().now().nanoseconds
            self.set_state("playing")
        now = self.get_clock().now().nanoseconds
        self.playback.advance((now - self._last_ns) * 1e-9)
        self._last_ns = now
        try:
            due = self.playback.due()
        except BagError as e:
            self.get_logger().error(str(e))
            self.set_state(f"error: {e}", ready=False)
            self.exit_code = 1
            self.done = True
            return
        stamp = ns_to_stamp(now)
        for _, frame in due:
            if frame.frame_index == 0 and self.pub_info is not None and frame.source_id in self.clip_info:
                self.pub_info.publish(String(data=json.dumps(self.clip_info[frame.source_id], sort_keys=True)))
            self.pub.publish(self._message(frame, stamp))
        if self.playback.loops != self._loops_seen:
            self._loops_seen = self.playback.loops
            self.set_state(f"playing (loop {self._loops_seen})")
        if self.playback.finished and not self.ended:
            self.ended = True
            self.set_state("end_of_bag")
            self.get_logger().info(f"end of bag: {self.playback.published} frames published")
            if self.params.exit_at_end:
                self.pub.wait_for_all_acked(Duration(seconds=5.0))
                self.done = True

    @staticmethod
    def _message(f: Frame, stamp) -> MotionFrame:
        return motion_frame_msg(
            stamp,
            source_id=f.source_id,
            frame_index=f.frame_index,
            source_time=f.source_time,
            live=f.live,
            last_frame=f.last_frame,
            joint_names=f.joint_names,
            position=f.position,
            velocity=f.velocity,
            base_orientation_6d=f.base_orientation_6d,
            root_position=f.root_position,
        )

    def destroy_node(self):
        self.bag.close()
        return super().destroy_node()


def main(args=None) -> None:
    raise SystemExit(run(BagPlayer, args))


if __name__ == "__main__":
    main()
