"""Clips -> window datasets for the motion prior (numpy only).

A *clip source* is any callable returning a list of clips; a clip is any object (or mapping)
with ``positions`` (T, J) rad, ``velocities`` (T, J) rad/s and ``joint_names``, like
``top_motion.clip.Clip`` (``source_id`` and ``dt`` are optional). Training code takes the
source as an argument, so tests run on :func:`synthetic_clips` and the real run on
:func:`bag_source` (rosbag2 bags through ``top_motion.bag.load_clips``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from top_core.config import comma_entries
from top_core.errors import BagError, InvalidInputError
from top_policies.vae.features import SOURCE_PERIOD, FrameLayout, build_frames

STD_FLOOR = 1e-2  # rad or rad/s: a joint that barely moves in training is not blown up by normalisation


@dataclass
class ClipArrays:
    """One clip in robot joint order."""

    source_id: str
    q: np.ndarray  # (T, J) rad, ``joint_names`` order of the robot
    dq: np.ndarray  # (T, J) rad/s
    dt: float = SOURCE_PERIOD

    @property
    def frames(self) -> int:
        return int(self.q.shape[0])


ClipSource = Callable[[], Sequence[object]]


def _field(obj: object, name: str, default=None):
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def as_clip_arrays(obj: object, joint_names: Sequence[str], index: int = 0) -> ClipArrays:
    """Validate one clip and reorder its columns into ``joint_names`` order."""
    sid = str(_field(obj, "source_id", f"clip{index}"))
    names = list(_field(obj, "joint_names", []) or [])
    q = np.asarray(_field(obj, "positions"), dtype=np.float64)
    dq = np.asarray(_field(obj, "velocities"), dtype=np.float64)
    unknown = [n for n in names if n not in joint_names]
    missing = [n for n in joint_names if n not in names]
    if unknown or missing:
        raise InvalidInputError(
            f"clip {sid!r}: unknown joints {unknown}, missing joints {missing}; expected {list(joint_names)}"
        )
    if q.ndim != 2 or q.shape[1] != len(names) or dq.shape != q.shape or q.shape[0] < 1:
        raise InvalidInputError(
            f"clip {sid!r}: positions {q.shape} / velocities {dq.shape} do not match {len(names)} joint names"
        )
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
        raise InvalidInputError(f"clip {sid!r}: positions or velocities contain NaN or inf")
    order = [names.index(n) for n in joint_names]
    dt = float(_field(obj, "dt", SOURCE_PERIOD) or SOURCE_PERIOD)
    return ClipArrays(sid, q[:, order], dq[:, order], dt)


def load_source(
    source: ClipSource, joint_names: Sequence[str], source_period: float = SOURCE_PERIOD, max_clips: int = 0
) -> list[ClipArrays]:
    clips = [as_clip_arrays(c, joint_names, i) for i, c in enumerate(source())]
    if max_clips:
        clips = clips[:max_clips]
    if not clips:
        raise InvalidInputError("the clip source returned no clips")
    bad = [c.source_id for c in clips if abs(c.dt - source_period) > 1e-9]
    if bad:
        raise InvalidInputError(f"{len(bad)} clip(s) (e.g. {bad[:3]}) are not {source_period} s per frame")
    return clips


def bag_source(path: str) -> ClipSource:
    """Clip source reading the rosbag2 motion bag at ``path``, or every bag in the folder ``path``."""

    def load() -> list[object]:
        if not os.path.exists(path):
            raise BagError(f"dataset {path} does not exist (generate it with `top dataset generate`)")
        from top_motion.bag import load_clips  # late: only the training/eval side needs bags

        if os.path.isfile(os.path.join(path, "metadata.yaml")):
            return list(load_clips(path))
        bags = sorted(d for d in os.listdir(path) if os.path.isfile(os.path.join(path, d, "metadata.yaml")))
        if not bags:
            raise BagError(f"{path} is neither a rosbag2 bag nor a folder of bags (no metadata.yaml)")
        return [c for b in bags for c in load_clips(os.path.join(path, b))]

    return load


def generator_source(spec: str, cache_dir: str = "cache/vae") -> ClipSource:
    """Clip source ``"generator:SET/SPLIT/N/SEED"``: N clips of top_motion's generator, cached as .npz.

    The generator is deterministic in (set, split, index, seed), so the cache is only for speed.
    """
    body = spec.removeprefix("generator:")
    try:
        set_name, split, n, seed = body.split("/")
        n, seed = int(n), int(seed)
    except ValueError:
        raise InvalidInputError(f"data source {spec!r} must look like generator:SET/SPLIT/N/SEED") from None

    def load() -> list[dict]:
        path = os.path.join(cache_dir, f"{set_name}_{split}_{n}_{seed}.npz")
        if os.path.isfile(path):
            with np.load(path, allow_pickle=False) as z:
                names = tuple(str(x) for x in z["joint_names"])
                ids = [str(x) for x in z["source_ids"]]
                bounds = z["bounds"]
                return [
                    {
                        "source_id": ids[i],
                        "joint_names": names,
                        "positions": z["positions"][a:b],
                        "velocities": z["velocities"][a:b],
                    }
                    for i, (a, b) in enumerate(bounds)
                ]
        from top_motion.generator import MotionGenerator  # late: training side only

        clips = list(MotionGenerator(set_name).clips(n, seed=seed, split=split))
        os.makedirs(cache_dir, exist_ok=True)
        ends = np.cumsum([c.frames for c in clips])
        np.savez_compressed(
            path + ".tmp.npz",
            joint_names=np.array(clips[0].joint_names),
            source_ids=np.array([c.source_id for c in clips]),
            bounds=np.stack([ends - [c.frames for c in clips], ends], axis=1),
            positions=np.concatenate([c.positions for c in clips]),
            velocities=np.concatenate([c.velocities for c in clips]),
        )
        os.replace(path + ".tmp.npz", path)
        return clips

    return load


def synthetic_source(spec: str) -> ClipSource:
    """Clip source ``"synthetic:N/FRAMES/SEED[/SPEED]"``: :func:`synthetic_clips` of the default robot."""
    try:
        parts = spec.removeprefix("synthetic:").split("/")
        n, frames, seed = int(parts[0]), int(parts[1]), int(parts[2])
        speed = float(parts[3]) if len(parts) > 3 else 1.0
    except (ValueError, IndexError):
        raise InvalidInputError(f"data source {spec!r} must look like synthetic:N/FRAMES/SEED[/SPEED]") from None

    def load() -> list[dict]:
        from top_core.robots import get_robot

        robot = get_robot()
        return synthetic_clips(
            robot.upper_joint_names, robot.default_positions[robot.upper_indices], n, frames, seed, speed
        )

    return load


def source_available(spec: str) -> bool:
    """Whether :func:`source_for` can load ``spec`` (generated sources always can)."""
    return all(part.startswith(("generator:", "synthetic:")) or os.path.exists(part) for part in _parts(spec))


def _parts(spec: str) -> list[str]:
    parts = comma_entries(spec)
    if parts is None:
        raise InvalidInputError(f"data source {spec!r} has an empty entry; give one source or several joined by commas")
    return parts


def source_for(spec: str) -> ClipSource:
    """A clip source from a config string: ``generator:...``, ``synthetic:...``, a bag path, or
    several of these joined by commas (their clips in that order)."""
    parts = _parts(spec)
    if len(parts) > 1:
        sources = [source_for(p) for p in parts]
        return lambda: [c for src in sources for c in src()]
    if spec.startswith("generator:"):
        return generator_source(spec)
    if spec.startswith("synthetic:"):
        return synthetic_source(spec)
    return bag_source(spec)


def synthetic_clips(
    joint_names: Sequence[str],
    default_q: np.ndarray,
    n_clips: int = 8,
    frames: int = 300,
    seed: int = 0,
    speed: float = 1.0,
    dt: float = SOURCE_PERIOD,
) -> list[dict]:
    """Sums of two sinusoids per joint around ``default_q``; velocities are exact derivatives.

    ``speed`` scales the frequencies (a stand-in for the faster test set T).
    """
    rng = np.random.default_rng(seed)
    j = len(joint_names)
    t = np.arange(frames)[:, None] * dt
    out = []
    for k in range(n_clips):
        q = np.repeat(np.asarray(default_q, dtype=np.float64)[None, :], frames, axis=0)
        dq = np.zeros((frames, j))
        for _ in range(2):
            a = rng.uniform(0.0, 0.3, j)
            w = 2 * np.pi * rng.uniform(0.1, 0.8, j) * speed
            p = rng.uniform(0, 2 * np.pi, j)
            q += a * np.sin(w * t + p)
            dq += a * w * np.cos(w * t + p)
        out.append(
            {
                "source_id": f"synthetic/{seed}/{k:04d}",
                "joint_names": tuple(joint_names),
                "positions": q,
                "velocities": dq,
                "dt": dt,
            }
        )
    return out


def split_clips(clips: list[ClipArrays], val_fraction: float, seed: int) -> tuple[list[ClipArrays], list[ClipArrays]]:
    """Hold out whole clips (windows of one clip overlap, so a frame split would leak)."""
    if val_fraction <= 0 or len(clips) < 2:
        return clips, []
    order = np.random.default_rng(seed).permutation(len(clips))
    n_val = max(1, int(round(val_fraction * len(clips))))
    val = set(order[:n_val].tolist())
    return [c for i, c in enumerate(clips) if i not in val], [c for i, c in enumerate(clips) if i in val]


def frame_statistics(clips: list[ClipArrays], layout: FrameLayout) -> tuple[np.ndarray, np.ndarray]:
    """Per-feature mean and std of the input frame over all frames of ``clips``.

    Root (relative to the window centre, so 0 for a standing robot) and orientation are not
    normalised: mean 0, std 1.
    """
    q = np.concatenate([c.q for c in clips])
    dq = np.concatenate([c.dq for c in clips])
    mean = np.zeros(layout.dim)
    std = np.ones(layout.dim)
    mean[layout.q], std[layout.q] = q.mean(0), np.maximum(q.std(0), STD_FLOOR)
    mean[layout.dq], std[layout.dq] = dq.mean(0), np.maximum(dq.std(0), STD_FLOOR)
    return mean, std


class WindowSet:
    """All frames of a set of clips, and windows gathered around chosen centre frames."""

    def __init__(self, clips: list[ClipArrays], window_half: int, stride: int):
        if not clips:
            raise InvalidInputError("a window set needs at least one clip")
        self.window_half = window_half
        self.stride = stride
        self.frames = np.concatenate([build_frames(c.q, c.dq) for c in clips]).astype(np.float32)
        lengths = np.array([c.frames for c in clips])
        self.starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        self.lengths = lengths
        self.offsets = np.arange(-window_half, window_half + 1) * stride

    def centers(self, every: int = 1, phase: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Global centre indices (every ``every``-th frame of each clip from ``phase``) and clip bounds."""
        g, lo, hi = [], [], []
        for s, n in zip(self.starts, self.lengths, strict=True):
            t = np.arange(min(phase, n - 1), n, every)
            g.append(s + t)
            lo.append(np.full(t.size, s))
            hi.append(np.full(t.size, s + n - 1))
        return np.concatenate(g), np.concatenate(lo), np.concatenate(hi)

    def gather(self, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(N, 2W+1, D) raw windows around global centres ``g``, edge-padded within each clip."""
        idx = np.clip(g[:, None] + self.offsets[None, :], lo[:, None], hi[:, None])
        return self.frames[idx]
