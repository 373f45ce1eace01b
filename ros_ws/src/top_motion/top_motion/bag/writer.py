"""Writing motion bags: an atomic rosbag2 MCAP writer and the clips-to-bag writer (no rclpy).

Bags are written to a hidden temporary folder beside the target and renamed at the end: an
interrupted write never leaves a folder that looks like a complete bag.
"""

from __future__ import annotations

import json
import os
import shutil
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from top_core.errors import BagError
from top_core.rotations import IDENTITY_6D
from top_motion.bag.layout import (
    BAG_EPOCH_NS,
    CLIP_INFO_TOPIC,
    CUSTOM_KEY,
    FRAME_ID,
    MOTION_TOPIC,
    MOTION_TYPE,
    STRING_TYPE,
    bag_size,
)
from top_motion.bag.typestore import ensure_type, typestore
from top_motion.clip import DT, Clip


def _reliable_qos():
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    return Qos(
        QosHistory.KEEP_LAST,
        500,
        QosReliability.RELIABLE,
        QosDurability.VOLATILE,
        zero,
        zero,
        QosLiveliness.AUTOMATIC,
        zero,
        False,
    )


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

    def add_topic(self, topic: str, typename: str, *, msgdef: str | None = None, rihs01: str | None = None, qos=None):
        """Connection for ``topic``; the definition comes from the typestore (or ``msgdef``)."""
        if msgdef is None:
            ensure_type(self.store, typename)
        profiles = [qos or _reliable_qos()]
        return self.writer.add_connection(
            topic,
            typename,
            typestore=self.store if msgdef is None else None,
            msgdef=msgdef,
            rihs01=rihs01,
            offered_qos_profiles=profiles,
        )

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


def frame_message(
    store,
    *,
    stamp_ns: int,
    source_id: str,
    frame_index: int,
    source_time: float,
    last_frame: bool,
    joint_names: Sequence[str],
    position: np.ndarray,
    velocity: np.ndarray,
    live: bool = False,
    root_position: Sequence[float] = (0.0, 0.0, 0.0),
):
    """A rosbags MotionFrame object (serialize with ``store.serialize_cdr``)."""
    T = store.types
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](
            sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000)
        ),
        frame_id=FRAME_ID,
    )
    return T[MOTION_TYPE](
        header=header,
        source_id=source_id,
        frame_index=int(frame_index),
        source_time=float(source_time),
        live=bool(live),
        last_frame=bool(last_frame),
        joint_names=list(joint_names),
        position=np.ascontiguousarray(position, dtype=np.float64),
        velocity=np.ascontiguousarray(velocity, dtype=np.float64),
        base_orientation_6d=IDENTITY_6D.copy(),
        root_position=np.asarray(root_position, dtype=np.float64),
    )


@dataclass
class BagSummary:
    path: Path
    clips: int
    frames: int
    size_bytes: int


def write_clips(
    path: str | Path,
    clips: Iterable[Clip],
    *,
    dataset: dict | None = None,
    compress: bool = True,
    overwrite: bool = False,
    root_position: Sequence[float] = (0.0, 0.0, 0.0),
) -> BagSummary:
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
                msg = frame_message(
                    store,
                    stamp_ns=t_ns + i * step,
                    source_id=clip.source_id,
                    frame_index=i,
                    source_time=round(i * clip.dt, 9),
                    last_frame=(i == clip.frames - 1),
                    joint_names=clip.joint_names,
                    position=clip.positions[i],
                    velocity=clip.velocities[i],
                    root_position=root_position,
                )
                raw.append(bytes(store.serialize_cdr(msg, MOTION_TYPE)))
            info = dict(clip.metadata)
            info.update(
                source_id=clip.source_id,
                category=clip.category,
                frames=clip.frames,
                crc32=_crc(raw),
                joint_names=list(clip.joint_names),
            )
            text = store.types[STRING_TYPE](data=json.dumps(info, sort_keys=True))
            w.write(c_info, t_ns, store.serialize_cdr(text, STRING_TYPE))
            for i, data in enumerate(raw):
                w.write(c_frames, t_ns + i * step, data)
            t_ns += clip.frames * step
            n_clips += 1
            n_frames += clip.frames
            categories[clip.category] = categories.get(clip.category, 0) + 1
        summary = dict(dataset or {})
        summary.update(
            clips=n_clips,
            frames=n_frames,
            categories=categories,
            joint_names=list(joint_names or ()),
            dt=DT,
            motion_topic=MOTION_TOPIC,
            clip_info_topic=CLIP_INFO_TOPIC,
        )
        w.set_custom(CUSTOM_KEY, summary)
    return BagSummary(Path(path), n_clips, n_frames, bag_size(path))


def _crc(raw: list[bytes]) -> int:
    crc = 0
    for r in raw:
        crc = zlib.crc32(r, crc)
    return crc
