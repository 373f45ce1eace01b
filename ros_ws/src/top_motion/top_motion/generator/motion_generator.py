"""The generator: seeded clips of one motion set, checked against the limits and for self-collision."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from top_core.errors import ConfigError, InvalidInputError, UnknownNameError
from top_core.robots import RobotDescription
from top_motion.clip import DT, Clip, motion_statistics
from top_motion.generator import set_m, set_r, set_t
from top_motion.generator.config import GENERATOR_VERSION, SPLITS, GeneratorConfig
from top_motion.generator.motion_set import MotionSet
from top_motion.generator.track import Reject, Track, quantize
from top_motion.kinematics import ARM_ROLES, SIDES, UpperBodyKinematics

MOTION_SETS: dict[str, MotionSet] = {s.name: s for s in (set_m.SET, set_t.SET, set_r.SET)}
# NOTE: a set's position in SETS is part of its random stream (the seed's spawn key): append only.
SETS = tuple(MOTION_SETS)  # R: training-only augmentation (see top_motion.generator.set_r)
CATEGORIES: dict[str, tuple[str, ...]] = {name: s.categories for name, s in MOTION_SETS.items()}


class MotionGenerator:
    """Clips of set ``set_name`` ("M", "T" or "R"). ``clip(index, seed, split)`` is deterministic.

    The set modules build their motion through this object: ``kin`` (the kinematics), ``rest``,
    ``waist``, ``role`` (side -> arm role -> joint index), ``side_sign``, ``vmax``, ``arm()``,
    ``set_left_angles()`` and ``mirror`` (arm role -> sign that maps a left-arm angle onto the
    right arm, from the robot's mirror map).
    """

    def __init__(
        self,
        set_name: str,
        config: GeneratorConfig | None = None,
        *,
        robot: RobotDescription | None = None,
        kinematics: UpperBodyKinematics | None = None,
    ):
        if set_name not in SETS:
            raise UnknownNameError("motion set", set_name, SETS)
        self.set_name = set_name
        self.motion_set = MOTION_SETS[set_name]
        self.config = config or GeneratorConfig()
        self.kin = kinematics or UpperBodyKinematics(
            robot, collision_margin=self.config.collision_margin, limit_margin=self.config.limit_margin
        )
        k = self.kin
        self.joint_names = k.joint_names
        self.rest = k.rest.copy()
        self.waist = int(k.torso_joints[0])
        self.role = k.role
        # y sign of each side (left of the robot is +y), from the model
        shoulders = k.shoulder_positions()
        self.side_sign = {s: float(np.sign(shoulders[i, 1])) for i, s in enumerate(SIDES)}
        self.vmax = self.config.velocity_fraction * k.velocity_limits
        self.mirror = self._arm_mirror()

    def _arm_mirror(self) -> dict[str, float]:
        """Arm role -> sign of the right-arm angle that mirrors a left-arm angle (sagittal symmetry)."""
        robot = self.kin.robot
        out = {}
        for r in ARM_ROLES:
            left, right = (self.joint_names[self.role[s][r]] for s in SIDES)
            image, sign = robot.mirror_of(left)
            if image != right:
                raise InvalidInputError(
                    f"robot {robot.name}: the mirror image of {left!r} is {image!r}, but the "
                    f"{r} joint of the {SIDES[1]} arm is {right!r}"
                )
            out[r] = sign
        return out

    @property
    def categories(self) -> tuple[str, ...]:
        return self.motion_set.categories

    # ------------------------------------------------------------ public API
    def clips(self, n: int, seed: int, split: str = "train", start: int = 0) -> Iterator[Clip]:
        for i in range(start, start + n):
            yield self.clip(i, seed, split)

    def clip(self, index: int, seed: int, split: str = "train", category: str | None = None) -> Clip:
        """Clip ``index`` of the stream (set, split, seed). Categories take turns by index."""
        if split not in SPLITS:
            raise UnknownNameError("split", split, SPLITS)
        if not (0 <= index < 10**6):
            raise ConfigError(f"clip index {index} outside [0, 1e6)")
        if not (0 <= seed < 2**63):
            raise ConfigError(f"seed {seed} outside [0, 2^63)")
        category = category or self.categories[index % len(self.categories)]
        if category not in self.categories:
            raise UnknownNameError(f"category of set {self.set_name}", category, self.categories)
        ss = np.random.SeedSequence(int(seed), spawn_key=(SETS.index(self.set_name), SPLITS.index(split), index))
        rng = np.random.default_rng(ss)
        cfg = self.config
        reasons: dict[str, int] = {}
        for attempt in range(cfg.max_attempts):
            target = float(rng.uniform(cfg.min_duration, cfg.max_duration))
            max_frames = int(math.floor(cfg.max_duration / DT + 1e-9)) + 1
            track = Track(self.rest, target, max_frames, check=self._check_segment)
            try:
                track.hold(rng.uniform(0.2, 0.5))
                self.motion_set.builders[category](self, rng, track)
                track.move(self.rest, self._return_speed(rng), min_time=0.6)
                track.hold(rng.uniform(0.2, 0.4))
                positions, velocities = quantize(track.array())
                self._check(positions, velocities)
            except Reject as e:
                key = str(e).split(":")[0]
                reasons[key] = reasons.get(key, 0) + 1
                continue
            source_id = f"{self.set_name}/{category}/{split}-{index:04d}"
            meta = {
                "source_id": source_id,
                "set": self.set_name,
                "split": split,
                "category": category,
                "index": index,
                "seed": int(seed),
                "attempts": attempt + 1,
                "rejections": reasons,
                "generator_version": GENERATOR_VERSION,
                "frames": len(positions),
                "dt": DT,
                "duration_s": round((len(positions) - 1) * DT, 4),
            }
            meta.update(motion_statistics(positions, velocities, self.joint_names))
            hands = np.array([self.kin.hand_positions(q) for q in positions[::2]])
            hand_speed = np.linalg.norm(np.diff(hands, axis=0), axis=2) / (2 * DT)
            meta["peak_hand_speed"] = round(float(hand_speed.max()), 4)
            return Clip(
                source_id=source_id,
                category=category,
                joint_names=self.joint_names,
                positions=positions,
                velocities=velocities,
                metadata=meta,
            )
        raise ConfigError(
            f"set {self.set_name}: could not generate clip {index} ({category}, seed {seed}, split "
            f"{split}) in {cfg.max_attempts} attempts; failures by reason: {reasons}"
        )

    def _check_segment(self, frames: np.ndarray) -> None:
        """Limits and self-collision of new frames (every ``collision_stride``-th and the last)."""
        if not self.kin.within_limits(frames.min(axis=0)) or not self.kin.within_limits(frames.max(axis=0)):
            raise Reject("position limit")
        hit = self.kin.first_collision(frames, stride=self.config.collision_stride)
        if hit is not None:
            raise Reject(f"self-collision: frame {hit[0]} {hit[1][:2]}")

    def _check(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """The whole clip, after quantization (collisions were checked segment by segment)."""
        if len(positions) < 2:
            raise Reject("empty clip")
        if (len(positions) - 1) * DT > self.config.max_duration + 1e-9:
            raise Reject("too long")
        if not self.kin.within_limits(positions.min(axis=0)) or not self.kin.within_limits(positions.max(axis=0)):
            raise Reject("position limit")
        if not np.all(np.abs(velocities) <= self.vmax):
            raise Reject("velocity limit")

    def _return_speed(self, rng: np.random.Generator) -> float:
        lo, hi = self.motion_set.return_speed
        return float(rng.uniform(lo, hi))

    # ------------------------------------------------------------ pose helpers of the set modules
    def arm(self, side: str, roles: tuple[str, ...] = ARM_ROLES) -> np.ndarray:
        """Indices (into the upper joints) of the ``roles`` joints of arm ``side``."""
        return np.array([self.role[side][r] for r in roles])

    def set_left_angles(self, q: np.ndarray, side: str, angles: dict[str, float]) -> None:
        """Write angles given for the left arm (mirrored onto the right) into ``q``."""
        for role, a in angles.items():
            q[self.role[side][role]] = (1.0 if side == SIDES[0] else self.mirror[role]) * a
