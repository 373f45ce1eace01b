"""Set T (unseen, harder): joint-space keyposes and rhythmic oscillations, faster and larger than
set M, from other generators, so that T is never a time-scaled copy of M.

Categories: ``overhead`` (both arms above the head), ``conducting``, ``dance``,
``asymmetric_swing`` and ``sudden_stop`` (fast moves that stop abruptly).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from top_motion.clip import DT
from top_motion.generator.motion_set import MotionSet
from top_motion.generator.profiles import envelope
from top_motion.generator.track import Track
from top_motion.kinematics import ARM_ROLES, SIDES

if TYPE_CHECKING:
    from top_motion.generator.motion_generator import MotionGenerator

# Keypose space, in left-arm angles (rad); roll > 0 is outward. Clipped to the limits.
POSE_RANGES = {
    "shoulder_pitch": (-2.9, 0.5),
    "shoulder_roll": (0.25, 1.6),
    "shoulder_yaw": (-1.0, 1.0),
    "elbow": (-0.5, 1.5),
    "wrist_roll": (-1.0, 1.0),
    "wrist_pitch": (-0.8, 0.8),
    "wrist_yaw": (-0.8, 0.8),
}


def _speed(rng) -> float:
    return float(rng.uniform(2.0, 4.5))


def _pose(
    g: MotionGenerator,
    rng,
    sides=SIDES,
    ranges: dict | None = None,
    base: np.ndarray | None = None,
    waist: tuple[float, float] = (-0.6, 0.6),
) -> np.ndarray:
    ranges = {**POSE_RANGES, **(ranges or {})}
    q = (g.rest if base is None else base).copy()
    q[g.waist] = rng.uniform(*waist)
    for s in sides:
        g.set_left_angles(q, s, {r: rng.uniform(*ranges[r]) for r in ARM_ROLES})
    return g.kin.clip(q)


def _oscillate(
    g: MotionGenerator,
    track: Track,
    amps: np.ndarray,
    freqs: np.ndarray,
    phases: np.ndarray,
    duration: float,
    ramp_in: float,
    ramp_out: float,
    vcap: float,
) -> None:
    """q(t) = q_now + env(t) * sum_k amps[:, k] sin(2 pi freqs[k] t + phases[:, k]).

    The envelope rises from zero and falls back to zero with zero slope, so the segment joins
    its neighbours at rest; a short ``ramp_out`` is an abrupt cut-off. Amplitudes shrink per
    joint so that the motion stays inside the safe limits around the current pose and its
    peak speed (envelope slope included) stays below ``vcap`` and the velocity limits.
    """
    centre = track.q
    room = np.minimum(centre - g.kin.safe_lower, g.kin.safe_upper - centre)
    reach_ = np.abs(amps).sum(axis=1)
    scale = np.minimum(1.0, room / np.maximum(reach_, 1e-12))
    n = int(round(duration / DT))
    t = np.arange(1, n + 1) * DT
    env = envelope(n + 1, int(round(ramp_in / DT)), int(round(ramp_out / DT)))[1:]
    wave = np.einsum(
        "jk,tjk->tj", amps, np.sin(2 * np.pi * freqs[None, None, :] * t[:, None, None] + phases[None, :, :])
    )
    offset = env[:, None] * wave
    peak = np.abs(np.diff(np.vstack([np.zeros(len(centre)), offset]), axis=0)).max(axis=0) / DT
    cap = np.minimum(vcap, g.vmax)
    scale = np.minimum(scale, cap / np.maximum(peak, 1e-12))
    track.append(centre + offset * scale[None, :])


def _zero_amps(g: MotionGenerator, k: int) -> tuple[np.ndarray, np.ndarray]:
    j = len(g.rest)
    return np.zeros((j, k)), np.zeros((j, k))


def _set_amp(g: MotionGenerator, amps, side: str, role: str, k: int, value: float, mirror: bool = True) -> None:
    s = g.mirror[role] if (mirror and side == SIDES[1]) else 1.0
    amps[g.role[side][role], k] = s * value


def overhead(g: MotionGenerator, rng, track: Track) -> None:
    v = _speed(rng)
    up = {
        "shoulder_pitch": (-2.9, -2.45),
        "shoulder_roll": (0.65, 1.1),
        "shoulder_yaw": (-0.4, 0.4),
        "elbow": (0.6, 1.5),
        "wrist_roll": (-0.5, 0.5),
        "wrist_pitch": (-0.5, 0.5),
        "wrist_yaw": (-0.5, 0.5),
    }
    for i in range(12):
        if i > 0 and track.remaining() < 4.0:
            break
        track.move(_pose(g, rng, ranges=up, waist=(-0.3, 0.3)), v)
        f = rng.uniform(1.0, 2.0)
        amps, ph = _zero_amps(g, 2)
        anti = rng.random() < 0.5
        for s in SIDES:
            _set_amp(g, amps, s, "shoulder_roll", 0, rng.uniform(0.15, 0.35))
            _set_amp(g, amps, s, "elbow", 0, rng.uniform(0.2, 0.5))
            _set_amp(g, amps, s, "wrist_roll", 1, rng.uniform(0.2, 0.5))
            _set_amp(g, amps, s, "wrist_pitch", 1, rng.uniform(0.2, 0.5))
            shift = np.pi if (anti and s == SIDES[1]) else 0.0
            ph[g.arm(s), :] = shift + rng.uniform(0, 0.5, (7, 1))
        _oscillate(
            g,
            track,
            amps,
            np.array([f, 2 * f]),
            ph,
            rng.uniform(1.5, 3.5),
            0.3,
            rng.uniform(0.1, 0.4),
            rng.uniform(4.0, 8.0),
        )
        if rng.random() < 0.5:  # arms out sideways, fast
            side_out = {"shoulder_pitch": (-1.8, -1.2), "shoulder_roll": (1.1, 1.5), "elbow": (1.0, 1.5)}
            track.move(_pose(g, rng, ranges=side_out, waist=(-0.2, 0.2)), v)
            track.hold(rng.uniform(0.2, 0.5))


def conducting(g: MotionGenerator, rng, track: Track) -> None:
    v = _speed(rng)
    for i in range(12):
        if i > 0 and track.remaining() < 4.0:
            break
        mode = str(rng.choice(["left", "right", "both"]))
        sides = list(SIDES) if mode == "both" else [mode]
        centre = {
            "shoulder_pitch": (-1.5, -0.9),
            "shoulder_roll": (0.4, 0.8),
            "shoulder_yaw": (-0.3, 0.3),
            "elbow": (0.1, 0.6),
            "wrist_roll": (-0.4, 0.4),
            "wrist_pitch": (-0.4, 0.4),
            "wrist_yaw": (-0.3, 0.3),
        }
        track.move(_pose(g, rng, sides, centre, base=track.q, waist=(-0.2, 0.2)), v)
        beat = rng.uniform(1.2, 2.2)
        meter = int(rng.choice([2, 3, 4]))
        freqs = np.array([beat, beat / meter])
        amps, ph = _zero_amps(g, 2)
        for s in sides:
            _set_amp(g, amps, s, "shoulder_pitch", 0, rng.uniform(0.35, 0.7))
            _set_amp(g, amps, s, "elbow", 0, rng.uniform(0.2, 0.4))
            _set_amp(g, amps, s, "wrist_pitch", 0, rng.uniform(0.2, 0.5))
            _set_amp(g, amps, s, "shoulder_roll", 1, rng.uniform(0.25, 0.5))
            _set_amp(g, amps, s, "shoulder_yaw", 1, rng.uniform(0.1, 0.3))
            ph[g.role[s]["elbow"], 0] = np.pi / 2
        amps[g.waist, 1] = rng.uniform(0.05, 0.2)
        # the cut-off at the end of a phrase: a short ramp, then silence
        _oscillate(g, track, amps, freqs, ph, rng.uniform(3.0, 5.5), 0.4, rng.uniform(0.1, 0.15), rng.uniform(4.0, 7.0))
        track.hold(rng.uniform(0.3, 0.8))


def dance(g: MotionGenerator, rng, track: Track) -> None:
    v = _speed(rng)
    for i in range(12):
        if i > 0 and track.remaining() < 4.0:
            break
        track.move(_pose(g, rng, ranges={"shoulder_pitch": (-2.2, 0.2)}), v)
        f = rng.uniform(0.8, 1.6)
        amps, ph = _zero_amps(g, 2)
        anti = rng.random() < 0.5
        for s in SIDES:
            for role, lo, hi in (
                ("shoulder_pitch", 0.4, 1.0),
                ("shoulder_roll", 0.2, 0.5),
                ("shoulder_yaw", 0.2, 0.5),
                ("elbow", 0.3, 0.6),
                ("wrist_roll", 0.3, 0.6),
                ("wrist_pitch", 0.2, 0.5),
            ):
                a = rng.uniform(lo, hi)
                _set_amp(g, amps, s, role, 0, a)
                _set_amp(g, amps, s, role, 1, 0.3 * a * rng.random())
            arm = g.arm(s)
            ph[arm, :] = rng.uniform(0, 2 * np.pi, (7, 2))
            if s == SIDES[1]:
                left = g.arm(SIDES[0])
                ph[arm, :] = ph[left, :] + (np.pi if anti else 0.0) + rng.uniform(-0.4, 0.4, (7, 2))
        amps[g.waist, 0] = rng.uniform(0.2, 0.5)
        _oscillate(g, track, amps, np.array([f, 2 * f]), ph, rng.uniform(2.5, 4.5), 0.3, 0.3, rng.uniform(4.0, 8.0))


def asymmetric_swing(g: MotionGenerator, rng, track: Track) -> None:
    v = _speed(rng)
    for i in range(12):
        if i > 0 and track.remaining() < 4.0:
            break
        lead = str(rng.choice(SIDES))
        other = SIDES[1 - SIDES.index(lead)]
        q = _pose(g, rng, [other], base=track.q, waist=(-0.2, 0.2))
        g.set_left_angles(
            q,
            lead,
            {
                "shoulder_pitch": rng.uniform(-1.0, -0.4),
                "shoulder_roll": rng.uniform(0.3, 0.6),
                "shoulder_yaw": 0.0,
                "elbow": rng.uniform(0.4, 1.2),
            },
        )
        track.move(g.kin.clip(q), v)
        f = rng.uniform(0.8, 1.3)
        freqs = np.array([f, f * rng.uniform(1.5, 2.5)])
        amps, ph = _zero_amps(g, 2)
        _set_amp(g, amps, lead, "shoulder_pitch", 0, rng.uniform(0.9, 1.4))
        _set_amp(g, amps, lead, "elbow", 0, rng.uniform(0.2, 0.4))
        ph[g.role[lead]["elbow"], 0] = np.pi / 2
        _set_amp(g, amps, other, "shoulder_roll", 1, rng.uniform(0.3, 0.6))
        _set_amp(g, amps, other, "shoulder_pitch", 1, rng.uniform(0.2, 0.5))
        _set_amp(g, amps, other, "elbow", 1, rng.uniform(0.2, 0.5))
        amps[g.waist, 0] = rng.uniform(0.2, 0.4)
        ph[g.waist, 0] = np.pi
        _oscillate(g, track, amps, freqs, ph, rng.uniform(3.0, 6.0), 0.4, rng.uniform(0.15, 0.4), rng.uniform(4.0, 8.0))


def sudden_stop(g: MotionGenerator, rng, track: Track) -> None:
    for i in range(20):
        if i > 1 and track.remaining() < 2.0:
            break
        v = rng.uniform(3.0, 5.5)
        mode = str(rng.choice(["left", "right", "both", "both"]))
        sides = list(SIDES) if mode == "both" else [mode]
        q = _pose(g, rng, sides, base=track.q)
        track.move(q, v, profile="sudden_stop", accel=rng.uniform(0.25, 0.45), decel=rng.uniform(0.05, 0.1))
        track.hold(rng.uniform(0.15, 0.7))


SET = MotionSet(
    name="T",
    builders={
        "overhead": overhead,
        "conducting": conducting,
        "dance": dance,
        "asymmetric_swing": asymmetric_swing,
        "sudden_stop": sudden_stop,
    },
    return_speed=(2.0, 4.0),
)
