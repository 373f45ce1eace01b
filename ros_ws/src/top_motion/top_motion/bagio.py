"""rosbag2 (MCAP) motion bags: write clips, read frames, load clips for training. No rclpy.

Layout of a motion bag (a rosbag2 folder, version 9, MCAP storage, zstd chunk compression):

- ``/reference/motion`` (``top_msgs/msg/MotionFrame``): every frame of every clip, clips back
  to back, 0.01 s apart on the bag clock (which starts at ``BAG_EPOCH_NS``, fixed so that a
  regenerated bag is byte-identical). Header stamps equal the bag timestamps.
- ``/reference/clip_info`` (``std_msgs/msg/String``): one JSON object per clip, written at the
  timestamp of the clip's first frame: its metadata (category, duration, peak joint speed,
  amplitude, ...) plus ``frames`` and ``crc32`` of the clip's serialized frames.
- ``metadata.yaml`` ``custom_data["top_motion"]``: JSON summary of the dataset (set, split,
  seed, clip count, joint names, generator version).

The message definitions are read from the ``.msg`` files and travel in the bag (MCAP schema
records), so any rosbag2 tool can read it. Bags are written to a hidden temporary folder
beside the target and renamed at the end: an interrupted write never leaves a folder that
looks like a complete bag.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import struct
import zlib
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from top_core.errors import BagError
from top_core.rotations import IDENTITY_6D
from top_motion.clip import DT, Clip, motion_statistics

MOTION_TOPIC = "/reference/motion"
CLIP_INFO_TOPIC = "/reference/clip_info"
MOTION_TYPE = "top_msgs/msg/MotionFrame"
STRING_TYPE = "std_msgs/msg/String"
BAG_EPOCH_NS = 1_700_000_000 * 1_000_000_000
FRAME_ID = "pelvis"
CUSTOM_KEY = "top_motion"
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")


# ---------------------------------------------------------------- message definitions
def msg_search_dirs(package: str) -> list[Path]:
    """Folders that may hold ``<package>``'s ``.msg`` files, most authoritative first."""
    dirs = []
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        dirs.append(Path(prefix) / "share" / package / "msg")
    try:
        spec = importlib.util.find_spec(package)  # finds, does not import
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py -> <prefix>/share/<package>/msg
        dirs.append(Path(spec.origin).resolve().parents[4] / "share" / package / "msg")
    dirs.append(Path(__file__).resolve().parents[2] / package / "msg")  # source tree: ros_ws/src/<package>
    return dirs


def find_msg_file(typename: str) -> Path:
    """The ``.msg`` file of ``pkg/msg/Name``; BagError listing the folders searched when missing."""
    parts = typename.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise BagError(f"message type {typename!r} is not of the form package/msg/Name")
    pkg, _, name = parts
    searched = msg_search_dirs(pkg)
    for d in searched:
        f = d / f"{name}.msg"
        if f.is_file():
            return f
    raise BagError(f"message type {typename!r}: no {name}.msg in {[str(d) for d in searched]}")


def ensure_type(store, typename: str) -> None:
    """Register ``typename`` (and, recursively, the types it uses) from its ``.msg`` file."""
    from rosbags.typesys import get_types_from_msg

    if typename in store.fielddefs:
        return
    types = get_types_from_msg(find_msg_file(typename).read_text(), typename)
    for fields in types.values():
        for dep in _field_types(fields):
            if dep not in store.fielddefs and dep not in types:
                ensure_type(store, dep)
    store.register(types)


def _field_types(fielddef) -> set[str]:
    """Names of the message types referenced by one parsed definition (consts, fields)."""
    out: set[str] = set()

    def walk(node):
        if isinstance(node, tuple):
            if len(node) == 2 and isinstance(node[1], str) and "/msg/" in node[1]:
                out.add(node[1])
            for x in node:
                walk(x)
        elif isinstance(node, list):
            for x in node:
                walk(x)

    walk(fielddef)
    return out


@lru_cache(maxsize=1)
def typestore():
    """A ROS 2 Jazzy typestore with ``top_msgs/msg/MotionFrame`` registered from its .msg file."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    ensure_type(store, MOTION_TYPE)
    return store


def _reliable_qos():
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, 500, QosReliability.RELIABLE, QosDurability.VOLATILE, zero, zero,
               QosLiveliness.AUTOMATIC, zero, False)


# ---------------------------------------------------------------- writing
def _empty_dir(path: Path) -> bool:
    return path.is_dir() and not any(path.iterdir())


class AtomicBagWriter:
    """A rosbag2 MCAP writer that builds the bag in a hidden folder and renames it on success.

        with AtomicBagWriter(path) as w:
            conn = w.add_topic("/x", "std_msgs/msg/String")
            w.write(conn, t_ns, raw_cdr_bytes)

    ``close()`` (or leaving the ``with`` block normally) finishes and renames; ``abort()`` (or an
    exception) deletes the partial folder.
    """

    def __init__(self, path: str | Path, *, compress: bool = True, overwrite: bool = False):
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        self.path = Path(path)
        # an empty folder (as `mktemp -d` makes) is a place to write the bag, not a bag
        if self.path.exists() and not overwrite and not _empty_dir(self.path):
            raise BagError(f"bag {self.path}: already exists and is not empty; choose another folder or remove it")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp_root = self.path.parent / f".{self.path.name}.partial-{os.getpid()}"
        if self._tmp_root.exists():
            shutil.rmtree(self._tmp_root)
        self._tmp_root.mkdir()
        self._overwrite = overwrite
        self.store = typestore()
        self.writer = Writer(self._tmp_root / self.path.name, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        self.written = 0
        self._done = False

    def add_topic(self, topic: str, typename: str, *, msgdef: str | None = None, rihs01: str | None = None,
                  qos=None):
        """Connection for ``topic``; the definition comes from the typestore (or ``msgdef``)."""
        if msgdef is None:
            ensure_type(self.store, typename)
        profiles = [qos or _reliable_qos()]
        return self.writer.add_connection(topic, typename, typestore=self.store if msgdef is None else None,
                                          msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=profiles)

    def set_custom(self, key: str, value: dict) -> None:
        self.writer.set_custom_data(key, json.dumps(value, sort_keys=True))

    def write(self, connection, timestamp_ns: int, data: bytes | memoryview) -> None:
        self.writer.write(connection, int(timestamp_ns), data)
        self.written += 1

    def close(self) -> Path:
        if self._done:
            return self.path
        self._done = True
        try:
            self.writer.close()
        except BaseException:
            shutil.rmtree(self._tmp_root, ignore_errors=True)
            raise
        if self.path.exists():
            if _empty_dir(self.path):
                self.path.rmdir()
            elif not self._overwrite:
                # keep the finished bag where it is rather than lose it
                raise BagError(f"bag {self.path}: appeared while writing; the finished bag is in {self._tmp_root}")
            else:
                shutil.rmtree(self.path)
        (self._tmp_root / self.path.name).rename(self.path)
        shutil.rmtree(self._tmp_root, ignore_errors=True)
        return self.path

    def abort(self) -> None:
        if self._done:
            return
        self._done = True
        try:
            self.writer.abort()
        finally:
            shutil.rmtree(self._tmp_root, ignore_errors=True)

    def __enter__(self) -> AtomicBagWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


def frame_message(store, *, stamp_ns: int, source_id: str, frame_index: int, source_time: float,
                  last_frame: bool, joint_names: Sequence[str], position: np.ndarray, velocity: np.ndarray,
                  live: bool = False, root_position: Sequence[float] = (0.0, 0.0, 0.0)):
    """A rosbags MotionFrame object (serialize with ``store.serialize_cdr``)."""
    T = store.types
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000)),
        frame_id=FRAME_ID)
    return T[MOTION_TYPE](
        header=header, source_id=source_id, frame_index=int(frame_index), source_time=float(source_time),
        live=bool(live), last_frame=bool(last_frame), joint_names=list(joint_names),
        position=np.ascontiguousarray(position, dtype=np.float64),
        velocity=np.ascontiguousarray(velocity, dtype=np.float64),
        base_orientation_6d=IDENTITY_6D.copy(), root_position=np.asarray(root_position, dtype=np.float64))


@dataclass
class BagSummary:
    path: Path
    clips: int
    frames: int
    size_bytes: int


def write_clips(path: str | Path, clips: Iterable[Clip], *, dataset: dict | None = None, compress: bool = True,
                overwrite: bool = False, root_position: Sequence[float] = (0.0, 0.0, 0.0)) -> BagSummary:
    """Write ``clips`` as a motion bag at ``path`` (a folder that must not exist yet).

    ``dataset``: JSON-able summary stored in metadata.yaml custom_data (clip and frame counts are
    added). ``root_position``: the constant r_t of every frame (m). NOTE: 0 by default, as the
    motion prior's features assume (standing: only the relative root matters); a consumer that
    needs the pelvis height adds ``robot.default_base_height``.
    """
    store = typestore()
    n_clips = n_frames = 0
    joint_names: tuple[str, ...] | None = None
    categories: dict[str, int] = {}
    with AtomicBagWriter(path, compress=compress, overwrite=overwrite) as w:
        c_frames = w.add_topic(MOTION_TOPIC, MOTION_TYPE)
        c_info = w.add_topic(CLIP_INFO_TOPIC, STRING_TYPE)
        t_ns = BAG_EPOCH_NS
        step = int(round(DT * 1e9))
        for clip in clips:
            if joint_names is None:
                joint_names = tuple(clip.joint_names)
            raw = []
            for i in range(clip.frames):
                msg = frame_message(store, stamp_ns=t_ns + i * step, source_id=clip.source_id, frame_index=i,
                                    source_time=round(i * clip.dt, 9), last_frame=(i == clip.frames - 1),
                                    joint_names=clip.joint_names, position=clip.positions[i],
                                    velocity=clip.velocities[i], root_position=root_position)
                raw.append(bytes(store.serialize_cdr(msg, MOTION_TYPE)))
            info = dict(clip.metadata)
            info.update(source_id=clip.source_id, category=clip.category, frames=clip.frames,
                        crc32=_crc(raw), joint_names=list(clip.joint_names))
            text = store.types[STRING_TYPE](data=json.dumps(info, sort_keys=True))
            w.write(c_info, t_ns, store.serialize_cdr(text, STRING_TYPE))
            for i, data in enumerate(raw):
                w.write(c_frames, t_ns + i * step, data)
            t_ns += clip.frames * step
            n_clips += 1
            n_frames += clip.frames
            categories[clip.category] = categories.get(clip.category, 0) + 1
        summary = dict(dataset or {})
        summary.update(clips=n_clips, frames=n_frames, categories=categories,
                       joint_names=list(joint_names or ()), dt=DT, motion_topic=MOTION_TOPIC,
                       clip_info_topic=CLIP_INFO_TOPIC)
        w.set_custom(CUSTOM_KEY, summary)
    return BagSummary(Path(path), n_clips, n_frames, bag_size(path))


def _crc(raw: list[bytes]) -> int:
    crc = 0
    for r in raw:
        crc = zlib.crc32(r, crc)
    return crc


def bag_size(path: str | Path) -> int:
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


# ---------------------------------------------------------------- reading
@dataclass
class Frame:
    """One MotionFrame as values (the player converts it to a message)."""

    timestamp_ns: int                 # bag time
    source_id: str
    frame_index: int
    source_time: float                # s
    live: bool
    last_frame: bool
    joint_names: tuple[str, ...]
    position: np.ndarray              # rad
    velocity: np.ndarray              # rad/s
    base_orientation_6d: np.ndarray
    root_position: np.ndarray         # m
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
            raise self._err(f"wrong message type {self.info_connection.msgtype!r}, expected {STRING_TYPE!r}",
                            CLIP_INFO_TOPIC)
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
            raise self._err(f"cannot read messages ({type(e).__name__}: {e}); the file is truncated or corrupted",
                            topic) from e

    def frames(self, start_ns: int | None = None, *, keep_raw: bool = False) -> Iterator[Frame]:
        """Frames in bag order from ``start_ns`` (bag time, ns), each validated."""
        fast = _FastFrameParser()
        checked: tuple[str, ...] | None = None
        for _, t, data in self._messages([self.connection], self.topic, start_ns):
            parsed = fast.parse(data)
            if parsed is None:
                try:
                    m = self.store.deserialize_cdr(data, MOTION_TYPE)
                except Exception as e:  # noqa: BLE001
                    raise self._err(f"message at t={t} ns does not deserialize as {MOTION_TYPE} "
                                    f"({type(e).__name__}: {e}); the bag is corrupted") from e
                parsed = (m.source_id, int(m.frame_index), float(m.source_time), bool(m.live), bool(m.last_frame),
                          tuple(m.joint_names), np.asarray(m.position, dtype=np.float64),
                          np.asarray(m.velocity, dtype=np.float64),
                          np.asarray(m.base_orientation_6d, dtype=np.float64),
                          np.asarray(m.root_position, dtype=np.float64))
            sid, index, source_time, live, last, names, pos, vel, ori, root = parsed
            if not (len(names) == len(pos) == len(vel)):
                raise self._err(f"frame {index} of {sid!r}: {len(names)} joint names, "
                                f"{len(pos)} positions, {len(vel)} velocities")
            if not (np.isfinite(pos).all() and np.isfinite(vel).all() and np.isfinite(source_time)):
                raise self._err(f"frame {index} of {sid!r}: NaN or infinite values")
            if self.expected_joints is not None and names is not checked:
                check_joint_names(names, self.expected_joints, self._err)
                checked = names
            yield Frame(timestamp_ns=int(t), source_id=sid, frame_index=index, source_time=source_time, live=live,
                        last_frame=last, joint_names=names, position=pos, velocity=vel, base_orientation_6d=ori,
                        root_position=root, raw=bytes(data) if keep_raw else b"")


class _FastFrameParser:
    """CDR (little endian) decoder specialised for MotionFrame, ~10x faster than the generic one.

    NOTE: it relies on the field order of MotionFrame.msg; any surprise (big endian, a length
    that runs past the end, bytes left over) makes ``parse`` return None and the caller falls
    back to the rosbags deserializer. A test checks both agree. Joint-name blocks repeat from
    frame to frame, so their decoded tuple is cached by their bytes.
    """

    def __init__(self):
        self._names_raw = b""
        self._names: tuple[str, ...] = ()

    def parse(self, data: bytes):
        try:
            return self._parse(memoryview(data))
        except (struct.error, ValueError, IndexError, UnicodeDecodeError):
            return None

    def _parse(self, buf):
        if bytes(buf[:2]) != b"\x00\x01":  # CDR_LE encapsulation
            return None
        b = buf[4:]  # offsets (and alignment) count from after the encapsulation header
        size = len(b)

        def string(o):
            o = (o + 3) & ~3
            (n,) = _U32.unpack_from(b, o)
            end = o + 4 + n
            if n < 1 or end > size:
                raise ValueError("string runs past the end")
            return bytes(b[o + 4:end - 1]).decode(), end

        _, o = string(8)  # after the stamp (int32 sec, uint32 nanosec): frame_id
        source_id, o = string(o)
        o = (o + 3) & ~3
        (frame_index,) = _U32.unpack_from(b, o)
        o = (o + 4 + 7) & ~7
        (source_time,) = _F64.unpack_from(b, o)
        live, last = bool(b[o + 8]), bool(b[o + 9])
        start = (o + 10 + 3) & ~3
        known = len(self._names_raw)
        if known and bytes(b[start:start + known]) == self._names_raw:
            o = start + known
        else:
            (count,) = _U32.unpack_from(b, start)
            names, o = [], start + 4
            for _ in range(count):
                name, o = string(o)
                names.append(name)
            self._names_raw, self._names = bytes(b[start:o]), tuple(names)
        arrays = []
        for _ in range(2):
            o = (o + 3) & ~3
            (n,) = _U32.unpack_from(b, o)
            o = ((o + 4 + 7) & ~7) if n else o + 4
            if o + 8 * n > size:
                raise ValueError("array runs past the end")
            arrays.append(np.frombuffer(b, dtype="<f8", count=n, offset=o).astype(np.float64))
            o += 8 * n
        o = (o + 7) & ~7
        if o + 72 != size:
            raise ValueError("bytes left over")
        tail = np.frombuffer(b, dtype="<f8", count=9, offset=o).astype(np.float64)
        return source_id, frame_index, source_time, live, last, self._names, arrays[0], arrays[1], tail[:6], tail[6:]


def check_joint_names(names: Sequence[str], expected: Sequence[str], err) -> None:
    """Names must be exactly the expected set (any order, no duplicates)."""
    if tuple(names) == tuple(expected):
        return
    unknown = [n for n in names if n not in expected]
    missing = [n for n in expected if n not in names]
    if unknown or missing or len(set(names)) != len(names):
        raise err(f"joint names do not match the robot: unknown {unknown}, missing {missing}"
                  f"{', duplicates' if len(set(names)) != len(names) else ''}; expected {list(expected)}")


def load_clips(path: str | Path, topic: str = MOTION_TOPIC, *, joint_names: Sequence[str] | None = None,
               verify: bool = True) -> list[Clip]:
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
            clips.append(Clip(source_id=sid, category=category, joint_names=expected, positions=pos,
                              velocities=vel, metadata=meta))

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
            "path": str(bag.path), "topic": topic, "frames": frames, "clips": len(infos) or None,
            "minutes": round(frames * DT / 60.0, 2), "categories": cats, "size_bytes": bag_size(bag.path),
            "dataset": bag.custom,
            "peak_joint_speed_max": max((i.get("peak_joint_speed", 0.0) for i in infos), default=None),
        }
