"""Seeded, reproducible generation of upper-body motion clips (waist yaw + both arms, 100 Hz).

Two evaluation sets with different generators, so that T is never a time-scaled copy of M,
and one training-only set:

- **M** (manipulation-like, moderate speed): hand targets sampled in the workspace in front
  of the robot, solved by inverse kinematics, joined by minimum-jerk segments; categories
  ``reach``, ``grasp_place``, ``handover``, ``wipe`` (a Cartesian circle or line followed by IK
  frame by frame) and ``pour`` (a wrist turn while holding).
- **T** (unseen, harder): joint-space keyposes and rhythmic oscillations, faster and larger;
  categories ``overhead`` (both arms above the head), ``conducting``, ``dance``,
  ``asymmetric_swing`` and ``sudden_stop`` (fast moves that stop abruptly).
- **R** (training augmentation, never evaluated): keyposes drawn uniformly inside the safe
  joint limits (every joint, waist included), joined by minimum-jerk moves at moderate speed
  with holds between them; category ``random_pose``. It covers the postures a teleoperator
  can reach that neither M nor T visits, so that the balance policy has seen them.

Every clip starts and ends in the rest pose, stays inside the joint limits shrunk by a margin
and below a fraction of the velocity limits, and has no self-collision at any frame (MuJoCo
contacts between robot geoms, base fixed). A clip that fails a check is generated again from
the same random stream, so ``clip(index, seed, split)`` always returns the same clip.

Positions are stored on a grid of ``POSITION_QUANTUM`` rad (7.6e-6 rad, far below any
encoder) and velocities are the exact central difference of the stored positions: both stay
exactly representable with few mantissa bits, which is what lets the bags compress.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from top_core.errors import ConfigError, UnknownNameError
from top_core.robots import RobotDescription
from top_motion.clip import DT, MAX_FRAMES, Clip, motion_statistics
from top_motion.kinematics import ARM_ROLES, SIDES, UpperBodyKinematics, reach

GENERATOR_VERSION = 1
SETS = ("M", "T", "R")  # R: training-only augmentation (see the module docstring)
SPLITS = ("train", "val", "test")
CATEGORIES: dict[str, tuple[str, ...]] = {
    "M": ("reach", "grasp_place", "handover", "wipe", "pour"),
    "T": ("overhead", "conducting", "dance", "asymmetric_swing", "sudden_stop"),
    "R": ("random_pose",),
}
POSITION_QUANTUM = 2.0**-17  # rad

# Mirror of a left-arm angle onto the right arm (sagittal symmetry): roll and yaw change sign.
MIRROR = {"shoulder_pitch": 1.0, "shoulder_roll": -1.0, "shoulder_yaw": -1.0, "elbow": 1.0,
          "wrist_roll": -1.0, "wrist_pitch": 1.0, "wrist_yaw": -1.0}

# Set T keypose space, in left-arm angles (rad); roll > 0 is outward. Clipped to the limits.
T_POSE_RANGES = {
    "shoulder_pitch": (-2.9, 0.5), "shoulder_roll": (0.25, 1.6), "shoulder_yaw": (-1.0, 1.0),
    "elbow": (-0.5, 1.5), "wrist_roll": (-1.0, 1.0), "wrist_pitch": (-0.8, 0.8), "wrist_yaw": (-0.8, 0.8),
}


@dataclass(frozen=True)
class GeneratorConfig:
    """Limits and sizes of generated clips (s, rad, m)."""

    min_duration: float = 8.0          # s, target duration drawn from [min, max] per clip
    max_duration: float = 14.99        # s, hard cap (MAX_FRAMES frames)
    limit_margin: float = 0.05         # rad kept from every position limit
    velocity_fraction: float = 0.8     # peak |velocity| <= this * limit
    collision_margin: float = 0.01     # m between robot links at every checked frame
    collision_stride: int = 1          # check every n-th frame for self-collision
    max_attempts: int = 40             # regenerations before giving up on a clip

    def __post_init__(self) -> None:
        limit = (MAX_FRAMES - 1) * DT
        if not (1.0 <= self.min_duration <= self.max_duration <= limit + 1e-9):
            raise ConfigError(f"durations: need 1 <= min_duration ({self.min_duration}) <= max_duration "
                              f"({self.max_duration}) <= {limit} s")
        if not (0.0 <= self.limit_margin <= 0.3):
            raise ConfigError(f"limit_margin={self.limit_margin} rad: valid range [0, 0.3]")
        if not (0.05 <= self.velocity_fraction <= 1.0):
            raise ConfigError(f"velocity_fraction={self.velocity_fraction}: valid range [0.05, 1]")
        if not (0.0 <= self.collision_margin <= 0.1):
            raise ConfigError(f"collision_margin={self.collision_margin} m: valid range [0, 0.1]")
        if not (1 <= self.collision_stride <= 10):
            raise ConfigError(f"collision_stride={self.collision_stride}: valid range [1, 10]")
        if not (1 <= self.max_attempts <= 1000):
            raise ConfigError(f"max_attempts={self.max_attempts}: valid range [1, 1000]")


class _Reject(Exception):
    """This attempt cannot be completed (unreachable target, limits, collision): draw again."""


# ---------------------------------------------------------------- time profiles
def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress s(tau) on [0, 1], zero velocity and acceleration at both ends."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


MIN_JERK_PEAK = 1.875  # max ds/dtau of min_jerk


def sudden_stop_profile(n: int, accel: float, decel: float) -> np.ndarray:
    """Progress s at frames 1..n of a move that accelerates over ``accel`` and stops within
    ``decel`` (fractions of the move): a cruise then an abrupt but smooth stop."""
    tau = np.arange(1, n + 1) / n
    up = min_jerk(np.clip(tau / accel, 0.0, 1.0))
    down = min_jerk(np.clip((1.0 - tau) / decel, 0.0, 1.0))
    v = up * down
    s = np.cumsum(v)
    return s / s[-1]


def _envelope(n: int, ramp_in: int, ramp_out: int) -> np.ndarray:
    t = np.arange(n)
    e = np.ones(n)
    if ramp_in > 0:
        e = np.minimum(e, min_jerk(np.clip(t / ramp_in, 0.0, 1.0)))
    if ramp_out > 0:
        e = np.minimum(e, min_jerk(np.clip((n - 1 - t) / ramp_out, 0.0, 1.0)))
    return e


# ---------------------------------------------------------------- trajectory under construction
class _Track:
    """Frames of one clip, appended segment by segment; every segment starts where the last ended."""

    def __init__(self, q0: np.ndarray, target_duration: float, max_frames: int,
                 check: Callable[[np.ndarray], None] | None = None):
        self.check = check
        self.chunks = [q0[None, :].copy()]
        self.q = q0.copy()
        self.n = 1
        self.target = target_duration
        self.max_frames = max_frames

    @property
    def time(self) -> float:
        return (self.n - 1) * DT

    def remaining(self) -> float:
        return self.target - self.time

    def append(self, frames: np.ndarray) -> None:
        if len(frames) == 0:
            return
        if self.n + len(frames) > self.max_frames:
            raise _Reject(f"clip longer than {self.max_frames} frames")
        if self.check is not None:  # fail fast: a rejected attempt stops at its first bad segment
            self.check(frames)
        self.chunks.append(frames)
        self.n += len(frames)
        self.q = frames[-1].copy()

    def move(self, q: np.ndarray, speed: float, *, min_time: float = 0.3, profile: str = "min_jerk",
             accel: float = 0.3, decel: float = 0.1) -> None:
        """Point-to-point joint move whose fastest joint peaks at ``speed`` rad/s."""
        dq = q - self.q
        dist = float(np.max(np.abs(dq)))
        if profile == "min_jerk":
            duration = max(min_time, MIN_JERK_PEAK * dist / speed)
            n = max(1, math.ceil(duration / DT))
            s = min_jerk(np.arange(1, n + 1) / n)
        else:
            peak = 1.0 / (1.0 - 0.5 * accel - 0.5 * decel)
            duration = max(min_time, peak * dist / speed)
            n = max(2, math.ceil(duration / DT))
            # NOTE: keep the stop at least 6 frames long, so that it is abrupt but not a step.
            s = sudden_stop_profile(n, accel, max(decel, 6.0 / n))
        self.append(self.q + s[:, None] * dq)

    def hold(self, duration: float) -> None:
        n = int(round(duration / DT))
        self.append(np.repeat(self.q[None, :], n, axis=0))

    def array(self) -> np.ndarray:
        return np.vstack(self.chunks)


# ---------------------------------------------------------------- the generator
class MotionGenerator:
    """Clips of set ``set_name`` ("M" or "T"). ``clip(index, seed, split)`` is deterministic."""

    def __init__(self, set_name: str, config: GeneratorConfig | None = None, *,
                 robot: RobotDescription | None = None, kinematics: UpperBodyKinematics | None = None):
        if set_name not in SETS:
            raise UnknownNameError("motion set", set_name, SETS)
        self.set_name = set_name
        self.config = config or GeneratorConfig()
        self.kin = kinematics or UpperBodyKinematics(
            robot, collision_margin=self.config.collision_margin, limit_margin=self.config.limit_margin)
        k = self.kin
        self.joint_names = k.joint_names
        self.rest = k.rest.copy()
        self.waist = int(k.torso_joints[0])
        self.role = k.role
        # y sign of each side (left of the robot is +y), from the model
        shoulders = k.shoulder_positions()
        self.side_sign = {s: float(np.sign(shoulders[i, 1])) for i, s in enumerate(SIDES)}
        self.vmax = self.config.velocity_fraction * k.velocity_limits
        self._builders: dict[str, Callable[[np.random.Generator, _Track], None]] = {
            "reach": self._m_reach, "grasp_place": self._m_grasp_place, "handover": self._m_handover,
            "wipe": self._m_wipe, "pour": self._m_pour,
            "overhead": self._t_overhead, "conducting": self._t_conducting, "dance": self._t_dance,
            "asymmetric_swing": self._t_asymmetric_swing, "sudden_stop": self._t_sudden_stop,
            "random_pose": self._r_random_pose,
        }

    @property
    def categories(self) -> tuple[str, ...]:
        return CATEGORIES[self.set_name]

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
            track = _Track(self.rest, target, max_frames, check=self._check_segment)
            try:
                track.hold(rng.uniform(0.2, 0.5))
                self._builders[category](rng, track)
                track.move(self.rest, self._return_speed(rng), min_time=0.6)
                track.hold(rng.uniform(0.2, 0.4))
                positions, velocities = quantize(track.array())
                self._check(positions, velocities)
            except _Reject as e:
                key = str(e).split(":")[0]
                reasons[key] = reasons.get(key, 0) + 1
                continue
            source_id = f"{self.set_name}/{category}/{split}-{index:04d}"
            meta = {
                "source_id": source_id, "set": self.set_name, "split": split, "category": category,
                "index": index, "seed": int(seed), "attempts": attempt + 1, "rejections": reasons,
                "generator_version": GENERATOR_VERSION, "frames": len(positions), "dt": DT,
                "duration_s": round((len(positions) - 1) * DT, 4),
            }
            meta.update(motion_statistics(positions, velocities, self.joint_names))
            hands = np.array([self.kin.hand_positions(q) for q in positions[::2]])
            hand_speed = np.linalg.norm(np.diff(hands, axis=0), axis=2) / (2 * DT)
            meta["peak_hand_speed"] = round(float(hand_speed.max()), 4)
            return Clip(source_id=source_id, category=category, joint_names=self.joint_names,
                        positions=positions, velocities=velocities, metadata=meta)
        raise ConfigError(f"set {self.set_name}: could not generate clip {index} ({category}, seed {seed}, split "
                          f"{split}) in {cfg.max_attempts} attempts; failures by reason: {reasons}")

    def _check_segment(self, frames: np.ndarray) -> None:
        """Limits and self-collision of new frames (every ``collision_stride``-th and the last)."""
        if not self.kin.within_limits(frames.min(axis=0)) or not self.kin.within_limits(frames.max(axis=0)):
            raise _Reject("position limit")
        hit = self.kin.first_collision(frames, stride=self.config.collision_stride)
        if hit is not None:
            raise _Reject(f"self-collision: frame {hit[0]} {hit[1][:2]}")

    def _check(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """The whole clip, after quantization (collisions were checked segment by segment)."""
        if len(positions) < 2:
            raise _Reject("empty clip")
        if (len(positions) - 1) * DT > self.config.max_duration + 1e-9:
            raise _Reject("too long")
        if not self.kin.within_limits(positions.min(axis=0)) or not self.kin.within_limits(positions.max(axis=0)):
            raise _Reject("position limit")
        if not np.all(np.abs(velocities) <= self.vmax):
            raise _Reject("velocity limit")

    def _return_speed(self, rng: np.random.Generator) -> float:
        lo, hi = {"M": (0.6, 1.0), "T": (2.0, 4.0), "R": (1.5, 2.5)}[self.set_name]
        return float(rng.uniform(lo, hi))

    # ------------------------------------------------------------ pose helpers
    def _arm(self, side: str, roles: tuple[str, ...] = ARM_ROLES) -> np.ndarray:
        return np.array([self.role[side][r] for r in roles])

    def _set_left_angles(self, q: np.ndarray, side: str, angles: dict[str, float]) -> None:
        """Write angles given for the left arm (mirrored onto the right) into ``q``."""
        for role, a in angles.items():
            q[self.role[side][role]] = (1.0 if side == SIDES[0] else MIRROR[role]) * a

    def _workspace(self, rng: np.random.Generator, side: str, kind: str, yaw: float) -> np.ndarray:
        """A hand target (m, world) in front of the robot, in the torso frame turned by ``yaw``."""
        sy = self.side_sign[side]
        if kind == "front":
            p = np.array([rng.uniform(0.22, 0.42), sy * rng.uniform(0.0, 0.35), rng.uniform(0.85, 1.3)])
        elif kind == "table":
            p = np.array([rng.uniform(0.25, 0.40), sy * rng.uniform(0.04, 0.30), rng.uniform(0.82, 0.92)])
        elif kind == "pour":
            p = np.array([rng.uniform(0.28, 0.36), sy * rng.uniform(0.02, 0.12), rng.uniform(1.0, 1.12)])
        else:
            raise UnknownNameError("workspace", kind, ("front", "table", "pour"))
        return _rotz(yaw) @ p

    def _starts(self, base: np.ndarray, sides: list[str]) -> list[np.ndarray]:
        """IK start postures: the current pose first, then canned elbow placements."""
        starts = [base]
        for pitch in (-0.7, -1.3):
            for roll in (0.35, 0.7):
                for yaw in (0.0, 0.6, -0.6):
                    for elbow in (0.1, 0.8):
                        q = base.copy()
                        for s in sides:
                            self._set_left_angles(q, s, {"shoulder_pitch": pitch, "shoulder_roll": roll,
                                                         "shoulder_yaw": yaw, "elbow": elbow})
                        starts.append(q)
        return starts

    def _solve(self, q_from: np.ndarray, targets: dict[str, np.ndarray], *, waist: float | None = None,
               wrists: dict[str, np.ndarray] | None = None) -> np.ndarray:
        base = q_from.copy()
        if waist is not None:
            base[self.waist] = waist
        for side, w in (wrists or {}).items():
            base[self._arm(side, ARM_ROLES[4:])] = w
        base = self.kin.clip(base)
        res = reach(self.kin, targets, self._starts(base, list(targets)))
        if res is None:
            raise _Reject("unreachable target")
        return res.q

    def _sample_solve(self, rng: np.random.Generator, q_from: np.ndarray, make_targets, *, waist: float,
                      wrists: dict[str, np.ndarray] | None = None, tries: int = 6):
        """Solve for targets drawn by ``make_targets(rng)``, drawing again when unreachable."""
        for _ in range(tries):
            targets = make_targets(rng)
            try:
                return self._solve(q_from, targets, waist=waist, wrists=wrists), targets
            except _Reject:
                continue
        raise _Reject("unreachable target")

    def _wrists(self, rng: np.random.Generator, sides, scale: float = 0.3) -> dict[str, np.ndarray]:
        return {s: rng.uniform(-scale, scale, 3) for s in sides}

    def _only(self, q_now: np.ndarray, q_new: np.ndarray, sides) -> np.ndarray:
        """q_now with the joints of ``sides`` taken from q_new."""
        out = q_now.copy()
        for s in sides:
            idx = self._arm(s)
            out[idx] = q_new[idx]
        return out

    # ------------------------------------------------------------ set M
    def _m_speed(self, rng) -> tuple[float, Callable[[], float]]:
        return float(rng.uniform(0.8, 1.5)), (lambda: float(rng.uniform(0.3, 0.7)))

    def _m_reach(self, rng, track: _Track) -> None:
        speed, pause = self._m_speed(rng)
        for i in range(12):
            if i > 1 and track.remaining() < 4.0:
                break
            mode = rng.choice(["left", "right", "both"])
            sides = list(SIDES) if mode == "both" else [str(mode)]
            yaw = float(rng.uniform(-0.35, 0.35))
            q, _ = self._sample_solve(
                rng, track.q, lambda r, sides=sides, yaw=yaw: {s: self._workspace(r, s, "front", yaw) for s in sides},
                waist=yaw, wrists=self._wrists(rng, sides))
            track.move(q, speed)
            track.hold(pause())
            if rng.random() < 0.4:
                track.move(self.rest, speed)
                track.hold(pause())

    def _pick(self, rng, track: _Track, side: str, speed: float, pause, yaw: float) -> np.ndarray:
        """Approach a table point from above, descend, grasp, lift. Returns the grasp target."""
        def approach(r):
            p = self._workspace(r, side, "table", yaw)
            return {side: p + np.array([0.0, 0.0, r.uniform(0.06, 0.1)])}
        q_pre, tg = self._sample_solve(rng, track.q, approach, waist=yaw, wrists=self._wrists(rng, [side]))
        pick = tg[side] - np.array([0.0, 0.0, 0.07])
        q_pick = self._solve(q_pre, {side: pick})
        q_lift = self._solve(q_pick, {side: pick + np.array([0.0, 0.0, rng.uniform(0.1, 0.15)])})
        track.move(q_pre, speed)
        track.move(q_pick, 0.5 * speed, min_time=0.6)
        track.hold(rng.uniform(0.4, 0.8))  # grasp
        track.move(q_lift, 0.7 * speed)
        return pick

    def _place(self, rng, track: _Track, side: str, speed: float, pause, yaw: float,
               spot: np.ndarray | None = None) -> None:
        """Carry to a table point (or ``spot``), lower, release, retreat upwards."""
        if spot is None:
            q_over, tg = self._sample_solve(
                rng, track.q,
                lambda r: {side: self._workspace(r, side, "table", yaw) + np.array([0.0, 0.0, 0.1])},
                waist=yaw)
            spot = tg[side] - np.array([0.0, 0.0, 0.1])
        else:
            q_over = self._solve(track.q, {side: spot + np.array([0.0, 0.0, 0.1])}, waist=yaw)
        q_down = self._solve(q_over, {side: spot})
        track.move(q_over, speed)
        track.move(q_down, 0.5 * speed, min_time=0.6)
        track.hold(pause())  # release
        track.move(q_over, 0.7 * speed)

    def _m_grasp_place(self, rng, track: _Track) -> None:
        speed, pause = self._m_speed(rng)
        for i in range(4):
            if i > 0 and track.remaining() < 7.0:
                break
            side = str(rng.choice(SIDES))
            self._pick(rng, track, side, speed, pause, float(rng.uniform(-0.3, 0.3)))
            self._place(rng, track, side, speed, pause, float(rng.uniform(-0.3, 0.3)))
            if rng.random() < 0.5:
                track.move(self.rest, speed)

    def _m_handover(self, rng, track: _Track) -> None:
        speed, pause = self._m_speed(rng)
        speed *= 1.25  # the longest categories move a little faster to fit in a clip
        giver = str(rng.choice(SIDES))
        taker = SIDES[1 - SIDES.index(giver)]
        yaw = float(rng.uniform(-0.2, 0.2))
        self._pick(rng, track, giver, speed, pause, yaw)
        for _ in range(6):
            centre = _rotz(yaw) @ np.array([rng.uniform(0.30, 0.38), rng.uniform(-0.03, 0.03), rng.uniform(0.95, 1.1)])
            gap = rng.uniform(0.10, 0.14)
            pg = centre + _rotz(yaw) @ np.array([0.0, self.side_sign[giver] * gap / 2, 0.0])
            pt = centre + _rotz(yaw) @ np.array([0.0, self.side_sign[taker] * gap / 2, 0.0])
            try:
                q_g = self._solve(track.q, {giver: pg}, waist=yaw)
                q_t = self._solve(q_g, {taker: pt}, wrists=self._wrists(rng, [taker]))
                break
            except _Reject:
                continue
        else:
            raise _Reject("unreachable target: hand-over point")
        track.move(q_g, speed)
        track.move(q_t, speed)
        track.hold(rng.uniform(0.5, 1.0))  # transfer
        track.move(self._only(track.q, self.rest, [giver]), speed)
        self._place(rng, track, taker, speed, pause, float(rng.uniform(-0.2, 0.2)))

    def _m_wipe(self, rng, track: _Track) -> None:
        speed, pause = self._m_speed(rng)
        side = str(rng.choice(SIDES))
        yaw = float(rng.uniform(-0.25, 0.25))

        def above(r):
            return {side: self._workspace(r, side, "table", yaw) + np.array([0.0, 0.0, 0.07])}
        q_above, tg = self._sample_solve(rng, track.q, above, waist=yaw, wrists=self._wrists(rng, [side], 0.2))
        q_on = self._solve(q_above, {side: tg[side] - np.array([0.0, 0.0, 0.07])})
        # The path starts where the hand actually is (IK leaves up to 1 mm), so the first path
        # frame does not jump to correct the residual.
        centre = self.kin.hand_positions(q_on)[SIDES.index(side)]
        track.move(q_above, speed)
        track.move(q_on, 0.5 * speed, min_time=0.6)
        duration = float(np.clip(track.remaining() - 3.0, 2.5, 6.0))
        n = int(round(duration / DT))
        t = np.arange(1, n + 1) * DT
        env = _envelope(n, 50, 50)
        freq = rng.uniform(0.5, 0.9)
        phase = 2 * np.pi * freq * t
        if rng.random() < 0.5:  # circles
            r = rng.uniform(0.03, 0.06)
            direction = rng.choice([-1.0, 1.0])
            off = np.stack([r * (np.cos(direction * phase) - 1.0), r * np.sin(direction * phase), 0 * t], axis=1)
        else:  # strokes along a random direction on the table
            a = rng.uniform(0.05, 0.10)
            ang = rng.uniform(0, np.pi)
            off = np.outer(a * np.sin(phase), [np.cos(ang), np.sin(ang), 0.0])
        path = centre + env[:, None] * off
        frames = np.empty((n, len(self.rest)))
        q = q_on.copy()
        for i in range(n):
            # NOTE: a tight tolerance: at the IK's default 1 mm it stalls for a few frames while
            # the hand creeps out of the envelope, then jumps (a velocity step).
            res = self.kin.solve(q, {side: path[i]}, posture=q_on, iterations=12, tol=1e-5)
            if res.error > 3e-3:
                raise _Reject("unreachable target: wipe path")
            q = res.q
            frames[i] = q
        track.append(frames)
        track.hold(pause())
        track.move(q_above, 0.7 * speed)

    def _m_pour(self, rng, track: _Track) -> None:
        speed, pause = self._m_speed(rng)
        speed *= 1.25
        side = str(rng.choice(SIDES))
        yaw = float(rng.uniform(-0.2, 0.2))
        pick = self._pick(rng, track, side, speed, pause, yaw)
        q_p, _ = self._sample_solve(rng, track.q, lambda r: {side: self._workspace(r, side, "pour", yaw)}, waist=yaw)
        track.move(q_p, speed)
        q_turn = q_p.copy()
        wr = self.role[side]["wrist_roll"]
        q_turn[wr] += (1.0 if side == SIDES[0] else MIRROR["wrist_roll"]) * rng.uniform(1.0, 1.5)
        q_turn = self.kin.clip(q_turn)
        track.move(q_turn, 0.8 * speed, min_time=0.7)
        track.hold(rng.uniform(0.6, 1.2))
        track.move(q_p, 0.8 * speed, min_time=0.7)
        self._place(rng, track, side, speed, pause, yaw, spot=pick)

    # ------------------------------------------------------------ set T
    def _t_speed(self, rng) -> float:
        return float(rng.uniform(2.0, 4.5))

    def _t_pose(self, rng, sides=SIDES, ranges: dict | None = None, base: np.ndarray | None = None,
                waist: tuple[float, float] = (-0.6, 0.6)) -> np.ndarray:
        ranges = {**T_POSE_RANGES, **(ranges or {})}
        q = (self.rest if base is None else base).copy()
        q[self.waist] = rng.uniform(*waist)
        for s in sides:
            self._set_left_angles(q, s, {r: rng.uniform(*ranges[r]) for r in ARM_ROLES})
        return self.kin.clip(q)

    def _oscillate(self, track: _Track, amps: np.ndarray, freqs: np.ndarray, phases: np.ndarray,
                   duration: float, ramp_in: float, ramp_out: float, vcap: float) -> None:
        """q(t) = q_now + env(t) * sum_k amps[:, k] sin(2 pi freqs[k] t + phases[:, k]).

        The envelope rises from zero and falls back to zero with zero slope, so the segment joins
        its neighbours at rest; a short ``ramp_out`` is an abrupt cut-off. Amplitudes shrink per
        joint so that the motion stays inside the safe limits around the current pose and its
        peak speed (envelope slope included) stays below ``vcap`` and the velocity limits.
        """
        centre = track.q
        room = np.minimum(centre - self.kin.safe_lower, self.kin.safe_upper - centre)
        reach_ = np.abs(amps).sum(axis=1)
        scale = np.minimum(1.0, room / np.maximum(reach_, 1e-12))
        n = int(round(duration / DT))
        t = np.arange(1, n + 1) * DT
        env = _envelope(n + 1, int(round(ramp_in / DT)), int(round(ramp_out / DT)))[1:]
        wave = np.einsum("jk,tjk->tj", amps, np.sin(2 * np.pi * freqs[None, None, :] * t[:, None, None]
                                                     + phases[None, :, :]))
        offset = env[:, None] * wave
        peak = np.abs(np.diff(np.vstack([np.zeros(len(centre)), offset]), axis=0)).max(axis=0) / DT
        cap = np.minimum(vcap, self.vmax)
        scale = np.minimum(scale, cap / np.maximum(peak, 1e-12))
        track.append(centre + offset * scale[None, :])

    def _zero_amps(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        j = len(self.rest)
        return np.zeros((j, k)), np.zeros((j, k))

    def _set_amp(self, amps, side: str, role: str, k: int, value: float, mirror: bool = True) -> None:
        s = MIRROR[role] if (mirror and side == SIDES[1]) else 1.0
        amps[self.role[side][role], k] = s * value

    def _t_overhead(self, rng, track: _Track) -> None:
        v = self._t_speed(rng)
        up = {"shoulder_pitch": (-2.9, -2.45), "shoulder_roll": (0.65, 1.1), "shoulder_yaw": (-0.4, 0.4),
              "elbow": (0.6, 1.5), "wrist_roll": (-0.5, 0.5), "wrist_pitch": (-0.5, 0.5), "wrist_yaw": (-0.5, 0.5)}
        for i in range(12):
            if i > 0 and track.remaining() < 4.0:
                break
            track.move(self._t_pose(rng, ranges=up, waist=(-0.3, 0.3)), v)
            f = rng.uniform(1.0, 2.0)
            amps, ph = self._zero_amps(2)
            anti = rng.random() < 0.5
            for s in SIDES:
                self._set_amp(amps, s, "shoulder_roll", 0, rng.uniform(0.15, 0.35))
                self._set_amp(amps, s, "elbow", 0, rng.uniform(0.2, 0.5))
                self._set_amp(amps, s, "wrist_roll", 1, rng.uniform(0.2, 0.5))
                self._set_amp(amps, s, "wrist_pitch", 1, rng.uniform(0.2, 0.5))
                shift = np.pi if (anti and s == SIDES[1]) else 0.0
                ph[self._arm(s), :] = shift + rng.uniform(0, 0.5, (7, 1))
            self._oscillate(track, amps, np.array([f, 2 * f]), ph, rng.uniform(1.5, 3.5), 0.3,
                            rng.uniform(0.1, 0.4), rng.uniform(4.0, 8.0))
            if rng.random() < 0.5:  # arms out sideways, fast
                side_out = {"shoulder_pitch": (-1.8, -1.2), "shoulder_roll": (1.1, 1.5), "elbow": (1.0, 1.5)}
                track.move(self._t_pose(rng, ranges=side_out, waist=(-0.2, 0.2)), v)
                track.hold(rng.uniform(0.2, 0.5))

    def _t_conducting(self, rng, track: _Track) -> None:
        v = self._t_speed(rng)
        for i in range(12):
            if i > 0 and track.remaining() < 4.0:
                break
            mode = str(rng.choice(["left", "right", "both"]))
            sides = list(SIDES) if mode == "both" else [mode]
            centre = {"shoulder_pitch": (-1.5, -0.9), "shoulder_roll": (0.4, 0.8), "shoulder_yaw": (-0.3, 0.3),
                      "elbow": (0.1, 0.6), "wrist_roll": (-0.4, 0.4), "wrist_pitch": (-0.4, 0.4),
                      "wrist_yaw": (-0.3, 0.3)}
            track.move(self._t_pose(rng, sides, centre, base=track.q, waist=(-0.2, 0.2)), v)
            beat = rng.uniform(1.2, 2.2)
            meter = int(rng.choice([2, 3, 4]))
            freqs = np.array([beat, beat / meter])
            amps, ph = self._zero_amps(2)
            for s in sides:
                self._set_amp(amps, s, "shoulder_pitch", 0, rng.uniform(0.35, 0.7))
                self._set_amp(amps, s, "elbow", 0, rng.uniform(0.2, 0.4))
                self._set_amp(amps, s, "wrist_pitch", 0, rng.uniform(0.2, 0.5))
                self._set_amp(amps, s, "shoulder_roll", 1, rng.uniform(0.25, 0.5))
                self._set_amp(amps, s, "shoulder_yaw", 1, rng.uniform(0.1, 0.3))
                ph[self.role[s]["elbow"], 0] = np.pi / 2
            amps[self.waist, 1] = rng.uniform(0.05, 0.2)
            # the cut-off at the end of a phrase: a short ramp, then silence
            self._oscillate(track, amps, freqs, ph, rng.uniform(3.0, 5.5), 0.4, rng.uniform(0.1, 0.15),
                            rng.uniform(4.0, 7.0))
            track.hold(rng.uniform(0.3, 0.8))

    def _t_dance(self, rng, track: _Track) -> None:
        v = self._t_speed(rng)
        for i in range(12):
            if i > 0 and track.remaining() < 4.0:
                break
            track.move(self._t_pose(rng, ranges={"shoulder_pitch": (-2.2, 0.2)}), v)
            f = rng.uniform(0.8, 1.6)
            amps, ph = self._zero_amps(2)
            anti = rng.random() < 0.5
            for s in SIDES:
                for role, lo, hi in (("shoulder_pitch", 0.4, 1.0), ("shoulder_roll", 0.2, 0.5),
                                     ("shoulder_yaw", 0.2, 0.5), ("elbow", 0.3, 0.6), ("wrist_roll", 0.3, 0.6),
                                     ("wrist_pitch", 0.2, 0.5)):
                    a = rng.uniform(lo, hi)
                    self._set_amp(amps, s, role, 0, a)
                    self._set_amp(amps, s, role, 1, 0.3 * a * rng.random())
                arm = self._arm(s)
                ph[arm, :] = rng.uniform(0, 2 * np.pi, (7, 2))
                if s == SIDES[1]:
                    left = self._arm(SIDES[0])
                    ph[arm, :] = ph[left, :] + (np.pi if anti else 0.0) + rng.uniform(-0.4, 0.4, (7, 2))
            amps[self.waist, 0] = rng.uniform(0.2, 0.5)
            self._oscillate(track, amps, np.array([f, 2 * f]), ph, rng.uniform(2.5, 4.5), 0.3, 0.3,
                            rng.uniform(4.0, 8.0))

    def _t_asymmetric_swing(self, rng, track: _Track) -> None:
        v = self._t_speed(rng)
        for i in range(12):
            if i > 0 and track.remaining() < 4.0:
                break
            lead = str(rng.choice(SIDES))
            other = SIDES[1 - SIDES.index(lead)]
            q = self._t_pose(rng, [other], base=track.q, waist=(-0.2, 0.2))
            self._set_left_angles(q, lead, {"shoulder_pitch": rng.uniform(-1.0, -0.4),
                                            "shoulder_roll": rng.uniform(0.3, 0.6), "shoulder_yaw": 0.0,
                                            "elbow": rng.uniform(0.4, 1.2)})
            track.move(self.kin.clip(q), v)
            f = rng.uniform(0.8, 1.3)
            freqs = np.array([f, f * rng.uniform(1.5, 2.5)])
            amps, ph = self._zero_amps(2)
            self._set_amp(amps, lead, "shoulder_pitch", 0, rng.uniform(0.9, 1.4))
            self._set_amp(amps, lead, "elbow", 0, rng.uniform(0.2, 0.4))
            ph[self.role[lead]["elbow"], 0] = np.pi / 2
            self._set_amp(amps, other, "shoulder_roll", 1, rng.uniform(0.3, 0.6))
            self._set_amp(amps, other, "shoulder_pitch", 1, rng.uniform(0.2, 0.5))
            self._set_amp(amps, other, "elbow", 1, rng.uniform(0.2, 0.5))
            amps[self.waist, 0] = rng.uniform(0.2, 0.4)
            ph[self.waist, 0] = np.pi
            self._oscillate(track, amps, freqs, ph, rng.uniform(3.0, 6.0), 0.4, rng.uniform(0.15, 0.4),
                            rng.uniform(4.0, 8.0))

    def _t_sudden_stop(self, rng, track: _Track) -> None:
        for i in range(20):
            if i > 1 and track.remaining() < 2.0:
                break
            v = rng.uniform(3.0, 5.5)
            mode = str(rng.choice(["left", "right", "both", "both"]))
            sides = list(SIDES) if mode == "both" else [mode]
            q = self._t_pose(rng, sides, base=track.q)
            track.move(q, v, profile="sudden_stop", accel=rng.uniform(0.25, 0.45), decel=rng.uniform(0.05, 0.1))
            track.hold(rng.uniform(0.15, 0.7))

    # ------------------------------------------------------------ set R
    def _r_random_pose(self, rng, track: _Track, tries: int = 25) -> None:
        """Uniform keyposes in the safe limits; a keypose whose move collides is drawn again
        (the track only grows by segments that passed their checks)."""
        lo, hi = self.kin.safe_lower, self.kin.safe_upper
        for i in range(12):
            if i > 0 and track.remaining() < 5.0:  # room for the return to rest
                break
            for _ in range(tries):
                q = rng.uniform(lo, hi)
                try:
                    track.move(q, float(rng.uniform(1.0, 2.5)), min_time=0.8)
                    break
                except _Reject:
                    continue
            else:
                raise _Reject("no collision-free keypose")
            track.hold(rng.uniform(0.3, 1.5))


def _rotz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quantize(positions: np.ndarray, quantum: float = POSITION_QUANTUM) -> tuple[np.ndarray, np.ndarray]:
    """Positions on the ``quantum`` grid and their exact central-difference velocities.

    NOTE: computed on integers so that velocity = (k[i+1] - k[i-1]) * quantum / (2 DT) is exact
    (1 / (2 DT) = 50 is an integer); ``np.gradient`` of the returned positions agrees to 1 ulp.
    """
    k = np.round(np.asarray(positions, dtype=np.float64) / quantum).astype(np.int64)
    inv2dt = round(0.5 / DT)
    if abs(inv2dt - 0.5 / DT) > 1e-9:
        raise ConfigError(f"DT={DT}: 1/(2 DT) must be an integer for exact velocities")
    v = np.empty(k.shape, dtype=np.int64)
    v[1:-1] = (k[2:] - k[:-2]) * inv2dt
    v[0] = (k[1] - k[0]) * 2 * inv2dt
    v[-1] = (k[-1] - k[-2]) * 2 * inv2dt
    return k.astype(np.float64) * quantum, v.astype(np.float64) * quantum
