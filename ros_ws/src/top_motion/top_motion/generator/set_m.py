"""Set M (manipulation-like, moderate speed): hand targets sampled in the workspace in front of
the robot, solved by inverse kinematics, joined by minimum-jerk segments.

Categories: ``reach``, ``grasp_place``, ``handover``, ``wipe`` (a Cartesian circle or line
followed by IK frame by frame) and ``pour`` (a wrist turn while holding).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from top_core.errors import UnknownNameError
from top_motion import kinematics
from top_motion.clip import DT
from top_motion.generator.motion_set import MotionSet
from top_motion.generator.profiles import envelope
from top_motion.generator.track import Reject, Track
from top_motion.kinematics import ARM_ROLES, SIDES

if TYPE_CHECKING:
    from top_motion.generator.motion_generator import MotionGenerator


def _speed(rng) -> tuple[float, Callable[[], float]]:
    """The clip's peak joint speed (rad/s) and a draw of one pause (s)."""
    return float(rng.uniform(0.8, 1.5)), (lambda: float(rng.uniform(0.3, 0.7)))


def _workspace(g: MotionGenerator, rng: np.random.Generator, side: str, kind: str, yaw: float) -> np.ndarray:
    """A hand target (m, world) in front of the robot, in the torso frame turned by ``yaw``."""
    sy = g.side_sign[side]
    if kind == "front":
        p = np.array([rng.uniform(0.22, 0.42), sy * rng.uniform(0.0, 0.35), rng.uniform(0.85, 1.3)])
    elif kind == "table":
        p = np.array([rng.uniform(0.25, 0.40), sy * rng.uniform(0.04, 0.30), rng.uniform(0.82, 0.92)])
    elif kind == "pour":
        p = np.array([rng.uniform(0.28, 0.36), sy * rng.uniform(0.02, 0.12), rng.uniform(1.0, 1.12)])
    else:
        raise UnknownNameError("workspace", kind, ("front", "table", "pour"))
    return _rotz(yaw) @ p


def _starts(g: MotionGenerator, base: np.ndarray, sides: list[str]) -> list[np.ndarray]:
    """IK start postures: the current pose first, then canned elbow placements."""
    starts = [base]
    for pitch in (-0.7, -1.3):
        for roll in (0.35, 0.7):
            for yaw in (0.0, 0.6, -0.6):
                for elbow in (0.1, 0.8):
                    q = base.copy()
                    for s in sides:
                        g.set_left_angles(
                            q, s, {"shoulder_pitch": pitch, "shoulder_roll": roll, "shoulder_yaw": yaw, "elbow": elbow}
                        )
                    starts.append(q)
    return starts


def _solve(
    g: MotionGenerator,
    q_from: np.ndarray,
    targets: dict[str, np.ndarray],
    *,
    waist: float | None = None,
    wrists: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    base = q_from.copy()
    if waist is not None:
        base[g.waist] = waist
    for side, w in (wrists or {}).items():
        base[g.arm(side, ARM_ROLES[4:])] = w
    base = g.kin.clip(base)
    res = kinematics.reach(g.kin, targets, _starts(g, base, list(targets)))
    if res is None:
        raise Reject("unreachable target")
    return res.q


def _sample_solve(
    g: MotionGenerator,
    rng: np.random.Generator,
    q_from: np.ndarray,
    make_targets,
    *,
    waist: float,
    wrists: dict[str, np.ndarray] | None = None,
    tries: int = 6,
):
    """Solve for targets drawn by ``make_targets(rng)``, drawing again when unreachable."""
    for _ in range(tries):
        targets = make_targets(rng)
        try:
            return _solve(g, q_from, targets, waist=waist, wrists=wrists), targets
        except Reject:
            continue
    raise Reject("unreachable target")


def _wrists(rng: np.random.Generator, sides, scale: float = 0.3) -> dict[str, np.ndarray]:
    return {s: rng.uniform(-scale, scale, 3) for s in sides}


def _only(g: MotionGenerator, q_now: np.ndarray, q_new: np.ndarray, sides) -> np.ndarray:
    """q_now with the joints of ``sides`` taken from q_new."""
    out = q_now.copy()
    for s in sides:
        idx = g.arm(s)
        out[idx] = q_new[idx]
    return out


def _pick(g: MotionGenerator, rng, track: Track, side: str, speed: float, pause, yaw: float) -> np.ndarray:
    """Approach a table point from above, descend, grasp, lift. Returns the grasp target."""

    def approach(r):
        p = _workspace(g, r, side, "table", yaw)
        return {side: p + np.array([0.0, 0.0, r.uniform(0.06, 0.1)])}

    q_pre, tg = _sample_solve(g, rng, track.q, approach, waist=yaw, wrists=_wrists(rng, [side]))
    pick = tg[side] - np.array([0.0, 0.0, 0.07])
    q_pick = _solve(g, q_pre, {side: pick})
    q_lift = _solve(g, q_pick, {side: pick + np.array([0.0, 0.0, rng.uniform(0.1, 0.15)])})
    track.move(q_pre, speed)
    track.move(q_pick, 0.5 * speed, min_time=0.6)
    track.hold(rng.uniform(0.4, 0.8))  # grasp
    track.move(q_lift, 0.7 * speed)
    return pick


def _place(
    g: MotionGenerator, rng, track: Track, side: str, speed: float, pause, yaw: float, spot: np.ndarray | None = None
) -> None:
    """Carry to a table point (or ``spot``), lower, release, retreat upwards."""
    if spot is None:
        q_over, tg = _sample_solve(
            g,
            rng,
            track.q,
            lambda r: {side: _workspace(g, r, side, "table", yaw) + np.array([0.0, 0.0, 0.1])},
            waist=yaw,
        )
        spot = tg[side] - np.array([0.0, 0.0, 0.1])
    else:
        q_over = _solve(g, track.q, {side: spot + np.array([0.0, 0.0, 0.1])}, waist=yaw)
    q_down = _solve(g, q_over, {side: spot})
    track.move(q_over, speed)
    track.move(q_down, 0.5 * speed, min_time=0.6)
    track.hold(pause())  # release
    track.move(q_over, 0.7 * speed)


def reach(g: MotionGenerator, rng, track: Track) -> None:
    speed, pause = _speed(rng)
    for i in range(12):
        if i > 1 and track.remaining() < 4.0:
            break
        mode = rng.choice(["left", "right", "both"])
        sides = list(SIDES) if mode == "both" else [str(mode)]
        yaw = float(rng.uniform(-0.35, 0.35))
        q, _ = _sample_solve(
            g,
            rng,
            track.q,
            lambda r, sides=sides, yaw=yaw: {s: _workspace(g, r, s, "front", yaw) for s in sides},
            waist=yaw,
            wrists=_wrists(rng, sides),
        )
        track.move(q, speed)
        track.hold(pause())
        if rng.random() < 0.4:
            track.move(g.rest, speed)
            track.hold(pause())


def grasp_place(g: MotionGenerator, rng, track: Track) -> None:
    speed, pause = _speed(rng)
    for i in range(4):
        if i > 0 and track.remaining() < 7.0:
            break
        side = str(rng.choice(SIDES))
        _pick(g, rng, track, side, speed, pause, float(rng.uniform(-0.3, 0.3)))
        _place(g, rng, track, side, speed, pause, float(rng.uniform(-0.3, 0.3)))
        if rng.random() < 0.5:
            track.move(g.rest, speed)


def handover(g: MotionGenerator, rng, track: Track) -> None:
    speed, pause = _speed(rng)
    speed *= 1.25  # the longest categories move a little faster to fit in a clip
    giver = str(rng.choice(SIDES))
    taker = SIDES[1 - SIDES.index(giver)]
    yaw = float(rng.uniform(-0.2, 0.2))
    _pick(g, rng, track, giver, speed, pause, yaw)
    for _ in range(6):
        centre = _rotz(yaw) @ np.array([rng.uniform(0.30, 0.38), rng.uniform(-0.03, 0.03), rng.uniform(0.95, 1.1)])
        gap = rng.uniform(0.10, 0.14)
        pg = centre + _rotz(yaw) @ np.array([0.0, g.side_sign[giver] * gap / 2, 0.0])
        pt = centre + _rotz(yaw) @ np.array([0.0, g.side_sign[taker] * gap / 2, 0.0])
        try:
            q_g = _solve(g, track.q, {giver: pg}, waist=yaw)
            q_t = _solve(g, q_g, {taker: pt}, wrists=_wrists(rng, [taker]))
            break
        except Reject:
            continue
    else:
        raise Reject("unreachable target: hand-over point")
    track.move(q_g, speed)
    track.move(q_t, speed)
    track.hold(rng.uniform(0.5, 1.0))  # transfer
    track.move(_only(g, track.q, g.rest, [giver]), speed)
    _place(g, rng, track, taker, speed, pause, float(rng.uniform(-0.2, 0.2)))


def wipe(g: MotionGenerator, rng, track: Track) -> None:
    speed, pause = _speed(rng)
    side = str(rng.choice(SIDES))
    yaw = float(rng.uniform(-0.25, 0.25))

    def above(r):
        return {side: _workspace(g, r, side, "table", yaw) + np.array([0.0, 0.0, 0.07])}

    q_above, tg = _sample_solve(g, rng, track.q, above, waist=yaw, wrists=_wrists(rng, [side], 0.2))
    q_on = _solve(g, q_above, {side: tg[side] - np.array([0.0, 0.0, 0.07])})
    # The path starts where the hand actually is (IK leaves up to 1 mm), so the first path
    # frame does not jump to correct the residual.
    centre = g.kin.hand_positions(q_on)[SIDES.index(side)]
    track.move(q_above, speed)
    track.move(q_on, 0.5 * speed, min_time=0.6)
    duration = float(np.clip(track.remaining() - 3.0, 2.5, 6.0))
    n = int(round(duration / DT))
    t = np.arange(1, n + 1) * DT
    env = envelope(n, 50, 50)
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
    frames = np.empty((n, len(g.rest)))
    q = q_on.copy()
    for i in range(n):
        # NOTE: a tight tolerance: at the IK's default 1 mm it stalls for a few frames while
        # the hand creeps out of the envelope, then jumps (a velocity step).
        res = g.kin.solve(q, {side: path[i]}, posture=q_on, iterations=12, tol=1e-5)
        if res.error > 3e-3:
            raise Reject("unreachable target: wipe path")
        q = res.q
        frames[i] = q
    track.append(frames)
    track.hold(pause())
    track.move(q_above, 0.7 * speed)


def pour(g: MotionGenerator, rng, track: Track) -> None:
    speed, pause = _speed(rng)
    speed *= 1.25
    side = str(rng.choice(SIDES))
    yaw = float(rng.uniform(-0.2, 0.2))
    pick = _pick(g, rng, track, side, speed, pause, yaw)
    q_p, _ = _sample_solve(g, rng, track.q, lambda r: {side: _workspace(g, r, side, "pour", yaw)}, waist=yaw)
    track.move(q_p, speed)
    q_turn = q_p.copy()
    wr = g.role[side]["wrist_roll"]
    q_turn[wr] += (1.0 if side == SIDES[0] else g.mirror["wrist_roll"]) * rng.uniform(1.0, 1.5)
    q_turn = g.kin.clip(q_turn)
    track.move(q_turn, 0.8 * speed, min_time=0.7)
    track.hold(rng.uniform(0.6, 1.2))
    track.move(q_p, 0.8 * speed, min_time=0.7)
    _place(g, rng, track, side, speed, pause, yaw, spot=pick)


def _rotz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


SET = MotionSet(
    name="M",
    builders={"reach": reach, "grasp_place": grasp_place, "handover": handover, "wipe": wipe, "pour": pour},
    return_speed=(0.6, 1.0),
)
