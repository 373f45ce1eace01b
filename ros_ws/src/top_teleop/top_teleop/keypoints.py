"""Operator keypoints: SMPL-style names, aliases, and a validated ``Pose`` (no rclpy).

Frame (the operator body frame of top_msgs/HumanPose): origin at the operator's pelvis, x
forward, y to the operator's left, z up, metres. Orientations are unit quaternions x y z w
(operator-frame-from-keypoint), as in geometry_msgs; an all-zero quaternion means "unknown"
for that keypoint (apps that track only some orientations send zeros for the rest).

Names: the 24 SMPL joints (``SMPL_NAMES``). ``canonical_name`` accepts the usual spellings:
``left_shoulder``, ``L_Shoulder``, ``LeftShoulder``, ``left-shoulder``, ``shoulder_l``,
``Left Shoulder``; ``torso``/``chest``/``thorax`` for ``spine3``; ``hips``/``root`` for
``pelvis``; ``clavicle`` for ``collar``; ``palm`` for ``hand``. The SMPL-H bone names
(``Pelvis, L_Hip, ..., Torso, Spine, Chest, L_Toe, L_Thorax, ...``: ``SMPLH_BONE_NAMES``) are read
as their own convention defines them (Torso is spine1, Spine spine2, Chest spine3, Thorax the
collar, Toe the foot) when a pose's names are in that convention (``naming_convention``); the
joints SMPL-H and SMPL-X add to SMPL (fingers, jaw, eyes) are accepted and dropped. Retargeting needs
``REQUIRED`` (shoulders, elbows, wrists); ``left_hand``/``right_hand`` (the hand's pointing
direction) and orientations are optional.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from top_core.errors import InvalidInputError, UnknownNameError

SIDES = ("left", "right")

# SMPL's 24 joints, in SMPL order.
SMPL_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
)
# What the teleop stack reads (the rest is accepted and carried, never used).
UPPER_BODY_NAMES: tuple[str, ...] = (
    "pelvis",
    "spine3",
    "neck",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
)
REQUIRED: tuple[str, ...] = (
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
)

# Bodies without a side, and sided parts, after lower-casing and separator normalisation.
_UNSIDED = {
    "pelvis": "pelvis",
    "hips": "pelvis",
    "hip_center": "pelvis",
    "root": "pelvis",
    "spine1": "spine1",
    "spine": "spine1",
    "spine2": "spine2",
    "spine3": "spine3",
    "torso": "spine3",
    "chest": "spine3",
    "upper_chest": "spine3",
    "thorax": "spine3",
    "neck": "neck",
    "head": "head",
}
_SIDED = {
    "hip": "hip",
    "knee": "knee",
    "ankle": "ankle",
    "foot": "foot",
    "collar": "collar",
    "clavicle": "collar",
    "shoulder": "shoulder",
    "elbow": "elbow",
    "wrist": "wrist",
    "hand": "hand",
    "palm": "hand",
}
_SIDE_TOKENS = {"l": "left", "left": "left", "r": "right", "right": "right"}

# SMPL-H's own bone names (the AMASS / SMPL+H kinematic tree), in SMPL order.
SMPLH_BONE_NAMES: tuple[str, ...] = (
    "Pelvis",
    "L_Hip",
    "R_Hip",
    "Torso",
    "L_Knee",
    "R_Knee",
    "Spine",
    "L_Ankle",
    "R_Ankle",
    "Chest",
    "L_Toe",
    "R_Toe",
    "Neck",
    "L_Thorax",
    "R_Thorax",
    "Head",
    "L_Shoulder",
    "R_Shoulder",
    "L_Elbow",
    "R_Elbow",
    "L_Wrist",
    "R_Wrist",
    "L_Hand",
    "R_Hand",
)
_SMPLH_UNSIDED = {"torso": "spine1", "spine": "spine2", "chest": "spine3"}
_SMPLH_SIDED = {"thorax": "collar", "toe": "foot"}
# Joints that SMPL-H (hands) and SMPL-X (hands, jaw, eyes) add to SMPL's 24: known, not used.
_FINGERS = ("index", "middle", "ring", "pinky", "thumb")
_EXTRA_UNSIDED = {"jaw"}
_EXTRA_SIDED = {"eye", "eye_smplhf"}

MAX_KEYPOINTS = 64
MAX_DISTANCE = 3.0  # m from the pelvis: beyond this a keypoint is a tracking error, not a pose


class KeypointError(InvalidInputError):
    """A pose failed validation. ``reason`` is a short code for counters (``non_finite``, ...)."""

    def __init__(self, reason: str, message: str):
        self.reason = reason
        super().__init__(message)


def _tokens(name: str) -> list[str]:
    s = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name.strip())  # leftShoulder -> left_Shoulder
    s = re.sub(r"(?<=[A-Z])(?=[A-Z][a-z])", "_", s)  # LShoulder -> L_Shoulder
    s = re.sub(r"[\s\-.]+", "_", s.lower())
    s = re.sub(r"_+(?=\d)", "", s)  # spine_3 -> spine3
    return [t for t in s.split("_") if t]


def _split_side(name: str) -> tuple[str | None, str]:
    toks = _tokens(name)
    side = None
    if len(toks) >= 2 and toks[0] in _SIDE_TOKENS:
        side, toks = _SIDE_TOKENS[toks[0]], toks[1:]
    elif len(toks) >= 2 and toks[-1] in _SIDE_TOKENS:
        side, toks = _SIDE_TOKENS[toks[-1]], toks[:-1]
    return side, "_".join(toks)


def naming_convention(names: Sequence[str]) -> str:
    """ "smpl_h" when the names are SMPL-H's bone names (a Thorax or Toe, or Torso with Chest),
    else "smpl" (SMPL / SMPL-X names and the usual aliases)."""
    parts = [_split_side(n) for n in names if isinstance(n, str)]
    sided = {p for s, p in parts if s is not None}
    unsided = {p for s, p in parts if s is None}
    return "smpl_h" if sided & set(_SMPLH_SIDED) or {"torso", "chest"} <= unsided else "smpl"


def is_extra_joint(name: str) -> bool:
    """A joint SMPL-H or SMPL-X adds to SMPL (fingers, jaw, eyes): accepted, not used."""
    side, part = _split_side(name)
    if side is None:
        return part in _EXTRA_UNSIDED
    return part in _EXTRA_SIDED or re.fullmatch(rf"({'|'.join(_FINGERS)})\d?", part) is not None


def canonical_name(name: str, convention: str = "smpl") -> str:
    """The SMPL name for ``name`` (see the module docstring for accepted spellings), read in
    ``convention`` ("smpl" or "smpl_h"). Raises UnknownNameError listing the SMPL names when
    nothing matches."""
    if not isinstance(name, str):
        raise UnknownNameError("keypoint", name, SMPL_NAMES)
    side, part = _split_side(name)
    if convention == "smpl_h":
        if side is None and part in _SMPLH_UNSIDED:
            return _SMPLH_UNSIDED[part]
        if side is not None and part in _SMPLH_SIDED:
            return f"{side}_{_SMPLH_SIDED[part]}"
    if side is None and part in _UNSIDED:
        return _UNSIDED[part]
    if side is not None and part in _SIDED:
        return f"{side}_{_SIDED[part]}"
    raise UnknownNameError("keypoint", name, SMPL_NAMES)


def canonical_names(names: Sequence[str], *, ignore_unknown: bool = False) -> tuple[list[str], list[int]]:
    """(canonical names, indices into ``names`` that were kept), in the names' own convention.
    Extra joints (fingers, jaw, eyes) are dropped; duplicates after aliasing fail."""
    convention = naming_convention(names)
    out: list[str] = []
    kept: list[int] = []
    for i, n in enumerate(names):
        try:
            c = canonical_name(n, convention)
        except UnknownNameError as e:
            if ignore_unknown or (isinstance(n, str) and is_extra_joint(n)):
                continue
            raise KeypointError("unknown_keypoint", str(e)) from None
        if c in out:
            raise KeypointError("duplicate_keypoint", f"keypoint {n!r} is {c!r}, which appears twice in {list(names)}")
        out.append(c)
        kept.append(i)
    return out, kept


@dataclass(frozen=True, eq=False)
class Pose:
    """One validated operator pose. Build with :func:`make_pose`.

    names: canonical SMPL names; positions (K, 3) m in the operator frame; orientations
    (K, 4) x y z w or None (zero rows: unknown); confidence (K,) in [0, 1] or None;
    time: s on the operator's clock.
    """

    names: tuple[str, ...]
    positions: np.ndarray
    orientations: np.ndarray | None = None
    confidence: np.ndarray | None = None
    time: float = 0.0

    def has(self, name: str) -> bool:
        return name in self.names

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise UnknownNameError("keypoint (in this pose)", name, self.names) from None

    def position(self, name: str) -> np.ndarray:
        return self.positions[self.index(name)]

    def orientation(self, name: str) -> np.ndarray | None:
        """(4,) x y z w, or None when the pose has no (or a zero) orientation for ``name``."""
        if self.orientations is None or name not in self.names:
            return None
        q = self.orientations[self.names.index(name)]
        return None if not np.any(q) else q

    def with_time(self, t: float) -> Pose:
        return Pose(self.names, self.positions, self.orientations, self.confidence, float(t))


def make_pose(
    names: Sequence[str],
    positions,
    orientations=None,
    confidence=None,
    time: float = 0.0,
    *,
    required: Sequence[str] = REQUIRED,
    ignore_unknown: bool = False,
    max_distance: float = MAX_DISTANCE,
) -> Pose:
    """Validate raw keypoints into a :class:`Pose`; raises KeypointError (with ``reason``).

    Checks: names known (or dropped with ``ignore_unknown``) and unique, ``required`` present,
    positions (K, 3) finite and within ``max_distance`` m of the pelvis, orientations (K, 4)
    finite and unit (or all zero), confidence (K,) in [0, 1], time finite.
    """
    names = list(names)
    if not (1 <= len(names) <= MAX_KEYPOINTS):
        raise KeypointError("schema", f"a pose has 1 to {MAX_KEYPOINTS} keypoints, got {len(names)}")
    try:
        pos = np.asarray(positions, dtype=np.float64)
    except (TypeError, ValueError):
        raise KeypointError("schema", "positions must be a list of [x, y, z] numbers") from None
    if pos.shape != (len(names), 3):
        raise KeypointError(
            "schema", f"positions has shape {pos.shape}, expected ({len(names)}, 3): one [x, y, z] per name"
        )
    ori = None
    if orientations is not None and len(orientations) > 0:
        try:
            ori = np.asarray(orientations, dtype=np.float64)
        except (TypeError, ValueError):
            raise KeypointError("schema", "orientations must be a list of [x, y, z, w] numbers") from None
        if ori.shape != (len(names), 4):
            raise KeypointError("schema", f"orientations has shape {ori.shape}, expected ({len(names)}, 4) or empty")
    conf = None
    if confidence is not None and len(confidence) > 0:
        try:
            conf = np.asarray(confidence, dtype=np.float64)
        except (TypeError, ValueError):
            raise KeypointError("schema", "confidence must be a list of numbers") from None
        if conf.shape != (len(names),):
            raise KeypointError("schema", f"confidence has {conf.size} values for {len(names)} keypoints")
    canon, kept = canonical_names(names, ignore_unknown=ignore_unknown)
    pos = pos[kept]
    ori = ori[kept] if ori is not None else None
    conf = conf[kept] if conf is not None else None
    missing = [r for r in required if r not in canon]
    if missing:
        raise KeypointError("missing_keypoint", f"pose lacks required keypoint(s) {missing}; it has {canon}")
    if not np.isfinite(time):
        raise KeypointError("non_finite", f"pose time={time!r} is not finite")
    bad = [canon[i] for i in np.flatnonzero(~np.all(np.isfinite(pos), axis=1))]
    if bad:
        raise KeypointError("non_finite", f"positions of {bad} are NaN or infinite")
    dist = np.linalg.norm(pos, axis=1)
    far = [f"{canon[i]} ({dist[i]:.2f} m)" for i in np.flatnonzero(~(dist <= max_distance))]
    if far:
        raise KeypointError(
            "out_of_range",
            f"keypoints {far} are farther than {max_distance} m from the pelvis "
            "(operator frame: origin at the pelvis, metres)",
        )
    if ori is not None:
        if not np.all(np.isfinite(ori)):
            raise KeypointError("non_finite", "orientations contain NaN or infinite values")
        n = np.linalg.norm(ori, axis=1)
        unit = np.abs(n - 1.0) <= 1e-2
        bad = [canon[i] for i in np.flatnonzero(~(unit | (n == 0.0)))]
        if bad:
            raise KeypointError(
                "bad_quaternion", f"orientations of {bad} are not unit quaternions (x y z w) nor all-zero (unknown)"
            )
        ori = np.where(unit[:, None], ori / np.where(n > 0, n, 1.0)[:, None], 0.0)
    if conf is not None:
        bad = [canon[i] for i in np.flatnonzero(~((0.0 <= conf) & (conf <= 1.0)))]
        if bad:
            raise KeypointError("bad_confidence", f"confidence of {bad} is outside [0, 1]")
    for a in (pos, ori, conf):
        if a is not None:
            a.setflags(write=False)
    return Pose(tuple(canon), pos, ori, conf, float(time))
