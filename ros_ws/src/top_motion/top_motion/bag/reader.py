"""Reading motion bags: validated frames, clips for training, a summary without decoding (no rclpy)."""

from __future__ import annotations

import json
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from top_core.errors import BagError
from top_motion.bag.cdr import FastFrameParser
from top_motion.bag.layout import CLIP_INFO_TOPIC, CUSTOM_KEY, MOTION_TOPIC, MOTION_TYPE, STRING_TYPE, bag_size
from top_motion.bag.typestore import typestore
from top_motion.clip import DT, Clip, motion_statistics


@dataclass
class Frame:
    """One MotionFrame as values (the player converts it to a message)."""

    timestamp_ns: int  # bag time
    source_id: str
    frame_index: int
    source_time: float  # s
    live: bool
    last_frame: bool
    joint_names: tuple[str, ...]
    position: np.ndarray  # rad
    velocity: np.ndarray  # rad/s
    base_orientation_6d: np.ndarray
    root_position: np.ndarray  # m
    raw: bytes = field(default=b"", repr=False)


class MotionBag:
    """An open motion bag, checked on open: the topic exists and carries MotionFrame.

        with MotionBag(path) as bag:
            for frame in bag.frames(): ...

    Every failure (missing, truncated or corrupted file, missing topic, wrong type, bad joint
    names, non-finite values) raises BagError naming the file, the topic and the problem.
    """

    def __init__(self, path: str | Path, topic: str = MOTION_TOPIC, *, expected_joints: Sequence[str] | None = None):
        self.path = Path(path)
        self.topic = topic
        self.expected_joints = tuple(expected_joints) if expected_joints is not None else None
        self.store = typestore()
        self._reader = None
        self._open()

    def _err(self, problem: str, topic: str | None = None) -> BagError:
        return BagError(f"bag {self.path}: topic {topic or self.topic}: {problem}")

    def _open(self) -> None:
        from rosbags.rosbag2 import Reader

        if not self.path.exists():
            raise self._err("bag does not exist")
        if self.path.is_dir() and not (self.path / "metadata.yaml").is_file():
            raise self._err("no metadata.yaml in the folder: not a rosbag2 bag, or an unfinished write")
        try:
            reader = Reader(self.path)
            reader.open()
        except Exception as e:  # noqa: BLE001 - every reader failure is a bad bag
            raise self._err(f"cannot open ({type(e).__name__}: {e}); the file is truncated or corrupted") from e
        self._reader = reader
        topics = {c.topic: c for c in reader.connections}
        if self.topic not in topics:
            self.close()
            raise self._err(f"topic missing; topics in the bag: {sorted(topics)}")
        conn = topics[self.topic]
        if conn.msgtype != MOTION_TYPE:
            self.close()
            raise self._err(f"wrong message type {conn.msgtype!r}, expected {MOTION_TYPE!r}")
        self.connection = conn
        self.info_connection = topics.get(CLIP_INFO_TOPIC)
        if self.info_connection is not None and self.info_connection.msgtype != STRING_TYPE:
            self.close()
            raise self._err(
                f"wrong message type {self.info_connection.msgtype!r}, expected {STRING_TYPE!r}", CLIP_INFO_TOPIC
            )
        self.frame_count = int(conn.msgcount)
        self.custom = {}
        meta = getattr(reader.storage, "metadata", None)  # only rosbag2 folders carry custom_data
        raw_custom = ((getattr(meta, "custom", None) or {}) if meta is not None else {}).get(CUSTOM_KEY)
        if raw_custom:
            try:
                self.custom = json.loads(raw_custom)
            except ValueError as e:
                raise self._err(f"custom_data[{CUSTOM_KEY!r}] is not JSON: {e}") from e

    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time)

    @property
    def end_ns(self) -> int:
        return int(self._reader.end_time)

    def close(self) -> None:
        if self._reader is not None:
            try:
                self._reader.close()
            except Exception:  # noqa: BLE001
                pass
            self._reader = None

    def __enter__(self) -> MotionBag:
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def clip_infos(self) -> list[dict]:
        """The JSON objects of /reference/clip_info, in bag order ([] when the topic is absent)."""
        if self.info_connection is None:
            return []
        out = []
        for _, _, data in self._messages([self.info_connection], CLIP_INFO_TOPIC):
            try:
                msg = self.store.deserialize_cdr(data, STRING_TYPE)
                out.append(json.loads(msg.data))
            except Exception as e:  # noqa: BLE001
                raise self._err(f"clip info message is not valid ({type(e).__name__}: {e})", CLIP_INFO_TOPIC) from e
        return out

    def _messages(self, connections, topic: str, start: int | None = None):
        try:
            yield from self._reader.messages(connections=connections, start=start)
        except BagError:
            raise
        except Exception as e:  # noqa: BLE001 - truncated chunks, bad compression, bad records
            raise self._err(
                f"cannot read messages ({type(e).__name__}: {e}); the file is truncated or corrupted", topic
            ) from e

    def frames(self, start_ns: int | None = None, *, keep_raw: bool = False) -> Iterator[Frame]:
        """Frames in bag order from ``start_ns`` (bag time, ns), each validated."""
        fast = FastFrameParser()
        checked: tuple[str, ...] | None = None
        for _, t, data in self._messages([self.connection], self.topic, start_ns):
            parsed = fast.parse(data)
            if parsed is None:
                try:
                    m = self.store.deserialize_cdr(data, MOTION_TYPE)
                except Exception as e:  # noqa: BLE001
                    raise self._err(
                        f"message at t={t} ns does not deserialize as {MOTION_TYPE} "
                        f"({type(e).__name__}: {e}); the bag is corrupted"
                    ) from e
                parsed = (
                    m.source_id,
                    int(m.frame_index),
                    float(m.source_time),
                    bool(m.live),
                    bool(m.last_frame),
                    tuple(m.joint_names),
                    np.asarray(m.position, dtype=np.float64),
                    np.asarray(m.velocity, dtype=np.float64),
                    np.asarray(m.base_orientation_6d, dtype=np.float64),
                    np.asarray(m.root_position, dtype=np.float64),
                )
            sid, index, source_time, live, last, names, pos, vel, ori, root = parsed
            if not (len(names) == len(pos) == len(vel)):
                raise self._err(
                    f"frame {index} of {sid!r}: {len(names)} joint names, {len(pos)} positions, {len(vel)} velocities"
                )
            if not (np.isfinite(pos).all() and np.isfinite(vel).all() and np.isfinite(source_time)):
                raise self._err(f"frame {index} of {sid!r}: NaN or infinite values")
            if self.expected_joints is not None and names is not checked:
                check_joint_names(names, self.expected_joints, self._err)
                checked = names
            yield Frame(
                timestamp_ns=int(t),
                source_id=sid,
                frame_index=index,
                source_time=source_time,
                live=live,
                last_frame=last,
                joint_names=names,
                position=pos,
                velocity=vel,
                base_orientation_6d=ori,
                root_position=root,
                raw=bytes(data) if keep_raw else b"",
            )


def check_joint_names(names: Sequence[str], expected: Sequence[str], err) -> None:
    """Names must be exactly the expected set (any order, no duplicates)."""
    if tuple(names) == tuple(expected):
        return
    unknown = [n for n in names if n not in expected]
    missing = [n for n in expected if n not in names]
    if unknown or missing or len(set(names)) != len(names):
        raise err(
            f"joint names do not match the robot: unknown {unknown}, missing {missing}"
            f"{', duplicates' if len(set(names)) != len(names) else ''}; expected {list(expected)}"
        )


def load_clips(
    path: str | Path, topic: str = MOTION_TOPIC, *, joint_names: Sequence[str] | None = None, verify: bool = True
) -> list[Clip]:
    """Every clip of a motion bag, joints reordered into ``joint_names`` (default: the robot's
    upper joints). ``verify`` checks frame continuity and each clip's crc32 from clip_info."""
    if joint_names is None:
        from top_core.robots import get_robot

        joint_names = get_robot().upper_joint_names
    expected = tuple(joint_names)
    with MotionBag(path, topic, expected_joints=expected) as bag:
        infos = {i["source_id"]: i for i in bag.clip_infos()}
        clips: list[Clip] = []
        cur: dict | None = None

        def finish(c: dict) -> None:
            sid = c["source_id"]
            info = infos.get(sid)
            pos, vel = np.array(c["pos"]), np.array(c["vel"])
            if verify and info is not None:
                if info.get("frames") is not None and info["frames"] != len(pos):
                    raise bag._err(f"clip {sid!r} has {len(pos)} frames, its clip_info says {info['frames']}")
                if info.get("crc32") is not None and info["crc32"] != c["crc"]:
                    raise bag._err(f"clip {sid!r}: crc32 of its frames does not match clip_info; the bag is corrupted")
            if verify and not c["closed"]:
                raise bag._err(f"clip {sid!r} ends without a last_frame flag (truncated bag?)")
            meta = dict(info) if info is not None else {"source_id": sid, **motion_statistics(pos, vel, expected)}
            meta.pop("joint_names", None)
            category = meta.get("category") or (sid.split("/")[1] if sid.count("/") >= 2 else "unknown")
            clips.append(
                Clip(
                    source_id=sid, category=category, joint_names=expected, positions=pos, velocities=vel, metadata=meta
                )
            )

        for f in bag.frames(keep_raw=verify):
            order = None if f.joint_names == expected else [f.joint_names.index(n) for n in expected]
            p = f.position if order is None else f.position[order]
            v = f.velocity if order is None else f.velocity[order]
            if cur is None or f.source_id != cur["source_id"] or f.frame_index == 0:
                if cur is not None:
                    finish(cur)
                if verify and f.frame_index != 0:
                    raise bag._err(f"clip {f.source_id!r} starts at frame {f.frame_index}, expected 0")
                cur = {"source_id": f.source_id, "pos": [], "vel": [], "crc": 0, "closed": False, "next": 0}
            if verify and f.frame_index != cur["next"]:
                raise bag._err(f"clip {f.source_id!r}: frame {f.frame_index} follows frame {cur['next'] - 1}")
            if verify:
                cur["crc"] = zlib.crc32(f.raw, cur["crc"])
            cur["pos"].append(p)
            cur["vel"].append(v)
            cur["next"] = f.frame_index + 1
            cur["closed"] = f.last_frame
        if cur is not None:
            finish(cur)
        if not clips:
            raise bag._err("no frames")
    return clips


def bag_info(path: str | Path, topic: str = MOTION_TOPIC) -> dict:
    """Summary of a motion bag without decoding its frames: counts, duration, size, dataset info."""
    with MotionBag(path, topic) as bag:
        infos = bag.clip_infos()
        cats: dict[str, int] = {}
        for i in infos:
            cats[i.get("category", "unknown")] = cats.get(i.get("category", "unknown"), 0) + 1
        frames = bag.frame_count
        return {
            "path": str(bag.path),
            "topic": topic,
            "frames": frames,
            "clips": len(infos) or None,
            "minutes": round(frames * DT / 60.0, 2),
            "categories": cats,
            "size_bytes": bag_size(bag.path),
            "dataset": bag.custom,
            "peak_joint_speed_max": max((i.get("peak_joint_speed", 0.0) for i in infos), default=None),
        }
