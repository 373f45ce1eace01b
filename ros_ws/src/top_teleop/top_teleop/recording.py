"""Recorded operator motion: CSV and NPZ files, and a player that samples them (no rclpy).

Keypoints are in the operator frame (top_teleop.keypoints: pelvis origin, x forward, y left,
z up, m); names may be any accepted alias and are stored canonical.

CSV layout (UTF-8, comma separated, one header row, one row per frame; lines starting with
``#`` are comments)::

    time,left_shoulder_x,left_shoulder_y,left_shoulder_z,left_elbow_x,...,right_wrist_qw
    0.00,0.0,0.19,0.48,...

- ``time``: s, strictly increasing (any origin; playback starts at the first row);
- ``<name>_x``, ``<name>_y``, ``<name>_z`` per keypoint (all three);
- optional ``<name>_qx``, ``<name>_qy``, ``<name>_qz``, ``<name>_qw`` (x y z w); keypoints
  without them get a zero ("unknown") orientation.

NPZ layout (``numpy.savez``; no pickled objects):

- ``times`` (T,) float, s, strictly increasing;
- ``names`` (K,) str;
- ``positions`` (T, K, 3) float, m;
- ``orientations`` (T, K, 4) float x y z w, optional (zero rows: unknown).

Every error names the file (and for CSV the line or column).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from top_core.config import check_range
from top_core.errors import InvalidInputError
from top_teleop.keypoints import REQUIRED, KeypointError, Pose, canonical_names, make_pose
from top_teleop.sources import PoseSample

AXES = ("x", "y", "z")
QUAT = ("qx", "qy", "qz", "qw")
NPZ_KEYS = ("times", "names", "positions", "orientations")


class RecordingError(InvalidInputError):
    """A recording file is missing, unreadable, or not in the documented layout."""


@dataclass(frozen=True)
class PoseRecording:
    times: np.ndarray  # (T,) s, strictly increasing
    names: tuple[str, ...]  # (K,) canonical
    positions: np.ndarray  # (T, K, 3) m
    orientations: np.ndarray | None  # (T, K, 4) x y z w or None
    source: str = "<memory>"

    @classmethod
    def create(
        cls,
        times,
        names: Sequence[str],
        positions,
        orientations=None,
        source: str = "<memory>",
        required: Sequence[str] = REQUIRED,
    ) -> PoseRecording:
        """Validate arrays into a recording; RecordingError names ``source`` and the problem."""
        try:
            t = np.asarray(times, dtype=np.float64)
            p = np.asarray(positions, dtype=np.float64)
            o = None if orientations is None else np.asarray(orientations, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise RecordingError(f"{source}: arrays are not numeric: {e}") from None
        if t.ndim != 1 or t.size < 1:
            raise RecordingError(f"{source}: times must be a 1-D array of at least one frame, got shape {t.shape}")
        if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
            raise RecordingError(f"{source}: times must be finite and strictly increasing")
        try:
            canon, kept = canonical_names([str(n) for n in names])
        except KeypointError as e:
            raise RecordingError(f"{source}: {e}") from None
        if p.shape != (t.size, len(canon), 3):
            raise RecordingError(
                f"{source}: positions has shape {p.shape}, expected ({t.size}, {len(canon)}, 3) "
                "(frames, keypoints, xyz)"
            )
        if o is not None and o.shape != (t.size, len(canon), 4):
            raise RecordingError(f"{source}: orientations has shape {o.shape}, expected ({t.size}, {len(canon)}, 4)")
        rec = cls(t, tuple(canon), p, o, source)
        # Validate every frame once, so that playback can never fail half-way.
        for k in range(t.size):
            try:
                make_pose(canon, p[k], None if o is None else o[k], time=t[k], required=required)
            except KeypointError as e:
                raise RecordingError(f"{source}: frame {k} (t={t[k]:.3f} s): {e}") from None
        for a in (t, p, o):
            if a is not None:
                a.setflags(write=False)
        return rec

    # ------------------------------------------------------------ files
    @classmethod
    def load(cls, path: str) -> PoseRecording:
        """Load a ``.csv`` or ``.npz`` recording (layouts in the module docstring)."""
        ext = os.path.splitext(path)[1].lower()
        if ext not in (".csv", ".npz"):
            raise RecordingError(f"{path}: unknown recording format {ext!r}; valid: ['.csv', '.npz']")
        if not os.path.isfile(path):
            raise RecordingError(f"{path}: recording file does not exist")
        return cls._load_csv(path) if ext == ".csv" else cls._load_npz(path)

    @classmethod
    def _load_npz(cls, path: str) -> PoseRecording:
        try:
            with np.load(path, allow_pickle=False) as z:
                keys = list(z.keys())
                missing = [k for k in NPZ_KEYS[:3] if k not in keys]
                if missing:
                    raise RecordingError(
                        f"{path}: missing array(s) {missing}; it has {keys}, the layout is "
                        f"times (T,), names (K,), positions (T, K, 3), orientations (T, K, 4) optional"
                    )
                unknown = [k for k in keys if k not in NPZ_KEYS]
                if unknown:
                    raise RecordingError(f"{path}: unknown array(s) {unknown}; valid: {list(NPZ_KEYS)}")
                arrays = {k: z[k] for k in keys}
        except RecordingError:
            raise
        except (OSError, ValueError, EOFError) as e:
            raise RecordingError(f"{path}: not a readable NPZ file ({e})") from None
        names = arrays["names"]
        if names.ndim != 1 or names.dtype.kind not in "US":
            raise RecordingError(f"{path}: names must be a 1-D string array, got {names.dtype} {names.shape}")
        return cls.create(
            arrays["times"], [str(n) for n in names], arrays["positions"], arrays.get("orientations"), source=path
        )

    @classmethod
    def _load_csv(cls, path: str) -> PoseRecording:
        try:
            with open(path, encoding="utf-8", newline="") as f:
                rows = [(i + 1, r) for i, r in enumerate(csv.reader(f)) if r and not r[0].lstrip().startswith("#")]
        except (OSError, UnicodeDecodeError, csv.Error) as e:
            raise RecordingError(f"{path}: cannot read CSV ({e})") from None
        if len(rows) < 2:
            raise RecordingError(f"{path}: needs a header row and at least one frame")
        header_line, header = rows[0]
        header = [h.strip() for h in header]
        if header[0].lower() != "time":
            raise RecordingError(f"{path}: line {header_line}: first column must be 'time', got {header[0]!r}")
        columns: dict[str, dict[str, int]] = {}
        for c, h in enumerate(header[1:], start=1):
            base, sep, suffix = h.rpartition("_")
            if not sep or suffix.lower() not in AXES + QUAT:
                raise RecordingError(f"{path}: column {c + 1} {h!r} is not <keypoint>_x|y|z or <keypoint>_qx|qy|qz|qw")
            slot = columns.setdefault(base, {})
            if suffix.lower() in slot:
                raise RecordingError(f"{path}: column {h!r} appears twice")
            slot[suffix.lower()] = c
        raw_names = list(columns)
        try:
            canon, _ = canonical_names(raw_names)
        except KeypointError as e:
            raise RecordingError(f"{path}: header: {e}") from None
        for n in raw_names:
            if not all(a in columns[n] for a in AXES):
                raise RecordingError(f"{path}: keypoint {n!r} needs columns {n}_x, {n}_y, {n}_z")
            q = [a for a in QUAT if a in columns[n]]
            if q and len(q) != 4:
                raise RecordingError(f"{path}: keypoint {n!r} has orientation columns {q}; give all of {list(QUAT)}")
        has_ori = any("qw" in columns[n] for n in raw_names)
        t = np.empty(len(rows) - 1)
        p = np.empty((len(rows) - 1, len(raw_names), 3))
        o = np.zeros((len(rows) - 1, len(raw_names), 4)) if has_ori else None
        for k, (line, r) in enumerate(rows[1:]):
            if len(r) != len(header):
                raise RecordingError(f"{path}: line {line}: {len(r)} values, the header has {len(header)}")
            try:
                vals = [float(v) for v in r]
            except ValueError as e:
                raise RecordingError(f"{path}: line {line}: {e}") from None
            t[k] = vals[0]
            for j, n in enumerate(raw_names):
                p[k, j] = [vals[columns[n][a]] for a in AXES]
                if o is not None and "qw" in columns[n]:
                    o[k, j] = [vals[columns[n][a]] for a in QUAT]
        return cls.create(t, canon, p, o, source=path)

    def save_npz(self, path: str) -> None:
        arrays = {"times": self.times, "names": np.array(self.names), "positions": self.positions.astype(np.float32)}
        if self.orientations is not None:
            arrays["orientations"] = self.orientations.astype(np.float32)
        np.savez_compressed(path, **arrays)

    def save_csv(self, path: str) -> None:
        header = ["time"] + [f"{n}_{a}" for n in self.names for a in AXES]
        if self.orientations is not None:
            header += [f"{n}_{a}" for n in self.names for a in QUAT]
        with open(path, "w", encoding="utf-8", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for k in range(self.times.size):
                row = [f"{self.times[k]:.6f}"] + [f"{v:.6f}" for v in self.positions[k].reshape(-1)]
                if self.orientations is not None:
                    row += [f"{v:.6f}" for v in self.orientations[k].reshape(-1)]
                w.writerow(row)

    # ------------------------------------------------------------ sampling
    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def pose_at(self, t: float) -> Pose:
        """Pose at ``t`` s after the first frame: linear interpolation (quaternions: normalised
        lerp on the shorter arc), held before the start and after the end."""
        if not np.isfinite(t):
            raise InvalidInputError(f"{self.source}: sample time {t!r} is not finite")
        tt = float(self.times[0]) + min(max(float(t), 0.0), self.duration)
        i = int(np.searchsorted(self.times, tt, side="right")) - 1
        i = min(max(i, 0), self.times.size - 1)
        j = min(i + 1, self.times.size - 1)
        a = 0.0 if j == i else (tt - self.times[i]) / (self.times[j] - self.times[i])
        pos = (1.0 - a) * self.positions[i] + a * self.positions[j]
        ori = None
        if self.orientations is not None:
            qa, qb = self.orientations[i], self.orientations[j]
            sign = np.where(np.sum(qa * qb, axis=1, keepdims=True) < 0.0, -1.0, 1.0)
            q = (1.0 - a) * qa + a * sign * qb
            n = np.linalg.norm(q, axis=1, keepdims=True)
            known = (np.any(qa, axis=1) & np.any(qb, axis=1))[:, None] & (n > 1e-9)
            ori = np.where(known, q / np.where(n > 1e-9, n, 1.0), 0.0)
        return make_pose(self.names, pos, ori, time=tt - float(self.times[0]), required=())


class FilePlayer:
    """Plays a recording on the caller's clock: ``rate`` recording seconds per clock second.

    The first ``poll`` starts the playback. From the end on it holds the last frame with
    ``finished=True``, or wraps around with ``loop``. Never stale.
    """

    def __init__(self, recording: PoseRecording, rate: float = 1.0, loop: bool = False):
        check_range("file rate", rate, 0.01, 100.0)
        self.recording = recording
        self.rate = float(rate)
        self.loop = bool(loop)
        self.start: float | None = None
        self.seq = 0
        self.loops = 0

    @classmethod
    def open(cls, path: str, rate: float = 1.0, loop: bool = False) -> FilePlayer:
        return cls(PoseRecording.load(path), rate, loop)

    def playhead(self, now: float) -> tuple[float, bool]:
        """(recording time, finished) at clock time ``now``."""
        if self.start is None:
            self.start = float(now)
        t = (float(now) - self.start) * self.rate
        d = self.recording.duration
        if self.loop and d > 0:
            if t < d:
                return t, False
            self.loops = int(t // d)
            return t - self.loops * d, False
        # NOTE: the frame that reaches the end is the last one (within rounding of t = k * period).
        return (t, False) if t < d - 1e-9 else (d, True)

    @property
    def duration(self) -> float:
        return self.recording.duration

    def calibration_poses(self, n: int, period: float, start: float = 0.0) -> list[Pose]:
        """``n`` frames ``period`` s apart from recording time ``start`` (a recording should
        start in the neutral pose; the session looks further when it does not)."""
        return [self.recording.pose_at(start + k * period) for k in range(n)]

    def poll(self, now: float) -> PoseSample:
        t, finished = self.playhead(now)
        self.seq += 1
        return PoseSample(self.recording.pose_at(t), False, self.seq, finished)

    def close(self) -> None:
        pass
