"""bag_recorder: records chosen topics to a rosbag2 MCAP bag without loss.

Lossless means: reliable, keep-all subscriptions; serialized messages (``raw=True``) written
as received, never decoded; the bag is built in a hidden folder beside ``output`` and renamed
when recording stops (on shutdown, or after ``max_messages``). Types come from the ``types``
parameter or from the live graph; message definitions from the ``.msg`` files, so that they
travel in the bag. Received, written and failed counts are in the NodeStatus state and in the
final log line. Bag writing is top_motion.bag.

With ``tf`` on and /joint_states among the topics, the bag also gets ``/tf`` and
``/robot_description`` (top_motion.bag.tf), so that Foxglove shows the robot moving in 3D; the
base pose comes from /sim/ground_truth and /imu, subscribed for this when they are not recorded.
These derived messages are counted apart: ``max_messages`` and the lost count are about the
recorded topics only.
"""

from __future__ import annotations

import importlib
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from top_core.errors import BagError, ConfigError
from top_core.link_frames import LinkFrames
from top_core.robots import get_robot
from top_motion.bag import AtomicBagWriter
from top_motion.bag.tf import JOINT_STATES_TOPIC, STATE_TOPICS, TfWriter
from top_ros.node import TopNode, run
from top_ros.params import declare, param


@dataclass(frozen=True)
class BagRecorderParams:
    topics: tuple = param(("/reference/motion",), "topics to record")
    # NOTE: a comma-separated string, not a list: top_ros.params cannot read back an empty list.
    types: str = param(
        "", "message type per topic, comma-separated, same order ('pkg/msg/Name'); empty: from the graph"
    )
    output: str = param("", "bag folder to create (empty: runs/bags/record_<UTC time>)")
    compress: bool = param(True, "zstd compression of the MCAP chunks")
    max_messages: int = param(0, "stop after this many messages in all (0: no limit)", 0, 2**31 - 1)
    discovery_timeout: float = param(
        10.0,
        "after this many s with a topic type still unknown: warn, and report ready with the topics found",
        0.1,
        3600.0,
    )
    tf: bool = param(
        True,
        "when /joint_states is recorded, also write /tf and /robot_description (URDF) so that 3D viewers "
        "show the robot",
    )


# the base-pose topics read for /tf only: a shallow queue, as they are not recorded
BASE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE)


def get_message(typename: str):
    """The Python class of ``pkg/msg/Name`` (what rosidl_runtime_py does, without the dependency)."""
    parts = typename.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ValueError(f"{typename!r} is not of the form package/msg/Name")
    return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])


def subscription_qos(publishers) -> tuple[QoSProfile, str]:
    """Reliable keep-all, unless a publisher is best effort (it would never match);
    transient local when every publisher is, so that latched messages are recorded."""
    pubs = list(publishers)
    best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
    latched = bool(pubs) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        depth=1000,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
    note = "best effort publisher: loss is possible" if best_effort else ""
    return profile, note


class BagRecorder(TopNode):
    # s a stopped recorder goes on taking what its publishers sent before they stopped (well
    # inside the launcher's 5 s between SIGINT and SIGTERM; top_ros.node.run_group)
    stop_drain = 2.0

    def __init__(self, **kwargs):
        super().__init__("bag_recorder", **kwargs)
        p = self.params = declare(self, BagRecorderParams)
        if not p.topics:
            raise ConfigError("parameter topics is empty: give the topics to record")
        if len(set(p.topics)) != len(p.topics):
            raise ConfigError(f"parameter topics has duplicates: {list(p.topics)}")
        types = [t.strip() for t in p.types.split(",")] if p.types.strip() else []
        if types and len(types) != len(p.topics):
            raise ConfigError(
                f"parameter types has {len(types)} entries {types} for {len(p.topics)} topics {list(p.topics)}"
            )
        self.wanted = {t: (types[i] if types else None) for i, t in enumerate(p.topics)}
        out = p.output or str(Path("runs") / "bags" / time.strftime("record_%Y%m%dT%H%M%SZ", time.gmtime()))
        self.writer = AtomicBagWriter(out, compress=p.compress)
        self.output = self.writer.path
        self.tf: TfWriter | None = None
        self.tf_failed = 0
        if p.tf and JOINT_STATES_TOPIC in self.wanted:
            try:
                self.tf = TfWriter(self.writer, LinkFrames.for_robot(get_robot()))
            except Exception as e:  # noqa: BLE001 - without the robot model the recording still works
                self.get_logger().warning(f"no /tf in this bag: cannot build the robot model ({e})")
        self.connections: dict[str, object] = {}
        self.subscriptions_by_topic: dict[str, object] = {}
        self.received: dict[str, int] = {t: 0 for t in p.topics}
        self.written: dict[str, int] = {t: 0 for t in p.topics}
        self.failed: dict[str, int] = {t: 0 for t in p.topics}
        self.done = False
        self.exit_code = 0
        self.closed = False
        self._t0 = time.monotonic()
        self._warned = False
        # steady-clock timers: in a lockstep graph sim time stands at 0 until every commander has
        # answered, and the bag player waits for this recorder's subscription before it starts,
        # so a sim-time discovery timer would never fire (the start-up hang of a loaded machine)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.1, self.on_discover, clock=steady)
        self.create_timer(1.0, self.publish_counts, clock=steady)
        self.get_logger().info(f"recording {list(p.topics)} to {self.output}")
        self.set_state(f"waiting for the types of {list(p.topics)}", ready=False)
        if self.tf is not None:
            # the base pose of the transforms, read (not recorded) when not among the topics
            for topic, typename in STATE_TOPICS.items():
                if topic not in self.wanted:
                    self.create_subscription(
                        get_message(typename),
                        topic,
                        lambda data, topic=topic: self.on_state(topic, data),
                        BASE_QOS,
                        raw=True,
                    )
        self.on_discover()

    # ------------------------------------------------------------ discovery
    def on_discover(self) -> None:
        if self.closed:
            return
        pending = [t for t in self.wanted if t not in self.subscriptions_by_topic]
        if not pending:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in pending:
            typename = self.wanted[topic]
            if typename is None:
                types = graph.get(topic, [])
                if len(types) > 1:
                    self.reject(topic, "ambiguous_type", f"{topic} has several types in the graph: {types}")
                    continue
                if not types:
                    continue
                typename = types[0]
            self._subscribe(topic, typename)
        pending = [t for t in self.wanted if t not in self.subscriptions_by_topic]
        if pending:
            if not self._warned and time.monotonic() - self._t0 > self.params.discovery_timeout:
                self._warned = True
                # recording what it has: a recorder must not hold a graph's start-up hostage (on a
                # loaded machine discovery of one publisher can take long); the rest is subscribed
                # as soon as it appears, and the status says what is still missing
                self.get_logger().warning(
                    f"still no publisher (type unknown) for {pending}; recording the other topics and waiting for these"
                )
                self.set_state(f"{self._counts_text()}; waiting for the types of {pending}", ready=True)
        else:
            self.set_state(self._counts_text(), ready=True)

    def _subscribe(self, topic: str, typename: str) -> None:
        try:
            msg_cls = get_message(typename)
        except (AttributeError, ModuleNotFoundError, ValueError) as e:
            self.reject(topic, "unknown_type", f"type {typename!r} of {topic} cannot be imported: {e}")
            return
        try:
            conn = self.writer.add_topic(topic, typename)
        except BagError as e:
            self.reject(topic, "no_definition", str(e))
            return
        profile, note = subscription_qos(self.get_publishers_info_by_topic(topic))
        if note:
            self.get_logger().warning(f"{topic}: {note}")
        self.connections[topic] = conn
        self.subscriptions_by_topic[topic] = self.create_subscription(
            msg_cls, topic, lambda data, topic=topic: self.on_message(topic, data), profile, raw=True
        )
        self.get_logger().info(f"recording {topic} ({typename}, {profile.reliability.name.lower()})")

    # ------------------------------------------------------------ recording
    def on_message(self, topic: str, data: bytes) -> None:
        if self.closed:
            return
        self.received[topic] += 1
        try:
            self.writer.write(self.connections[topic], self.get_clock().now().nanoseconds, data)
        except Exception as e:  # noqa: BLE001 - never let a write error kill the executor
            self.failed[topic] += 1
            self.reject(topic, "write_failed", f"could not write to {self.output}: {e}")
            return
        self.written[topic] += 1
        self.accept()
        self.on_state(topic, data)
        if self.params.max_messages and sum(self.written.values()) >= self.params.max_messages:
            self.finish()

    def on_state(self, topic: str, data: bytes) -> None:
        """Feed the transforms (a robot-state topic, recorded or not)."""
        if self.tf is None or self.closed:
            return
        try:
            self.tf.feed(topic, data, self.get_clock().now().nanoseconds)
        except Exception as e:  # noqa: BLE001 - a bad state costs its transforms, never the recording
            self.tf_failed += 1
            self.reject(topic, "tf_failed", f"no /tf from this message: {e}")

    def _counts_text(self) -> str:
        r, w = sum(self.received.values()), sum(self.written.values())
        return f"recording: received {r}, written {w}, failed {sum(self.failed.values())}"

    def publish_counts(self) -> None:
        if not self.closed and len(self.subscriptions_by_topic) == len(self.wanted):
            self.set_state(self._counts_text())

    def counts(self) -> dict[str, dict[str, int]]:
        return {
            t: {"received": self.received[t], "written": self.written[t], "failed": self.failed[t]} for t in self.wanted
        }

    def finish(self) -> Path | None:
        """Stop recording, close the bag and move it into place. Idempotent."""
        if self.closed:
            return self.output
        self.closed = True
        for sub in self.subscriptions_by_topic.values():
            try:
                self.destroy_subscription(sub)
            except Exception:  # noqa: BLE001 - the context may already be shut down (Ctrl-C)
                pass
        self.subscriptions_by_topic = {}
        r, w = sum(self.received.values()), sum(self.written.values())
        tf_text = ""
        if self.tf is not None:
            try:
                self.tf.flush(self.get_clock().now().nanoseconds)
            except Exception as e:  # noqa: BLE001 - the recorded topics matter more
                self.tf_failed += 1
                self.get_logger().warning(f"could not write the last /tf message: {e}")
            tf_text = f"; /tf {self.tf.written} messages ({self.tf_failed} states without)"
        try:
            path = self.writer.close()
        except Exception as e:  # noqa: BLE001
            self.get_logger().error(f"could not finish bag {self.output}: {e}")
            self.exit_code = 1
            self.done = True
            return None
        lost = r - w
        line = f"bag {path}: received {r}, written {w}, lost {lost}; per topic {self.counts()}{tf_text}"
        if self.context.ok():
            self.get_logger().info(line)
        else:  # after Ctrl-C the context is gone and /rosout with it
            print(f"[bag_recorder] {line}", file=sys.stderr, flush=True)
        try:
            self.set_state(f"closed: received {r}, written {w}, lost {lost}", ready=False)
        except Exception:  # noqa: BLE001 - as above
            pass
        self.exit_code = 0 if lost == 0 else 1
        self.done = True
        return path

    def destroy_node(self):
        self.finish()
        return super().destroy_node()

    def drain_progress(self) -> int:
        """Messages taken so far: the stop's drain (top_ros.node.run_group) waits for it to stand still."""
        return sum(self.received.values())


def main(args=None) -> None:
    # NOTE: SIGINT and SIGTERM start a drain (run_group, BagRecorder.stop_drain): the messages
    # already delivered are recorded, then destroy_node() closes and renames the bag. Only
    # SIGKILL leaves the hidden partial.
    raise SystemExit(run(BagRecorder, args))


if __name__ == "__main__":
    main()
