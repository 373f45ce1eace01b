"""Synthetic operator recordings for scripted teleop sessions (no rclpy).

``fast_wave()`` is the recording in ``bags/teleop/fast_wave.npz``: the nominal operator of
top_teleop.skeleton, 100 Hz, 10 s:

    0 - 1 s   neutral pose (arms hanging: the calibration pose)
    1 - 4 s   slow reach: right arm up to a wave (upper arm out to the side, forearm up),
              left forearm forward; the torso turns slowly by up to 0.15 rad
    4 - 6 s   fast wave: the right forearm swings +-0.6 rad in the frontal plane at 2.5 Hz
              (wrist ~2.4 m/s at the operator's size, ~8 rad/s at the elbow), amplitude
              ramped over 0.25 s
    6 - 9 s   slow return to neutral
    9 - 10 s  neutral

Segments are blended with minimum-jerk timing; 2 mm Gaussian keypoint noise (seeded).
Regenerate: ``python -m top_teleop.sample_motion --out bags/teleop/fast_wave.npz``.
"""

from __future__ import annotations

import argparse

import numpy as np

from top_teleop.recording import PoseRecording
from top_teleop.skeleton import NEUTRAL_FORE, NEUTRAL_HAND, NEUTRAL_UPPER, OperatorSkeleton, unit

WAVE_UPPER_RIGHT = unit([0.15, -1.0, -0.35])
WAVE_FORE_RIGHT = unit([0.15, 0.0, 1.0])
REACH_UPPER_LEFT = unit([0.25, 0.25, -1.0])
REACH_FORE_LEFT = unit([1.0, 0.1, 0.05])


def min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Unit-vector interpolation on the great circle from ``a`` to ``b``."""
    c = float(np.clip(a @ b, -1.0, 1.0))
    ang = np.arccos(c)
    if ang < 1e-6:
        return a.copy()
    return (np.sin((1 - s) * ang) * a + np.sin(s * ang) * b) / np.sin(ang)


REACH = (1.0, 4.0)  # s: slow reach up
WAVE = (4.0, 6.0)  # s: fast wave
RETURN = (6.0, 9.0)  # s: slow return


def _phase(t: float) -> float:
    """0 in neutral, 1 in the raised pose."""
    if t < REACH[1]:
        return min_jerk((t - REACH[0]) / (REACH[1] - REACH[0]))
    if t < RETURN[0]:
        return 1.0
    return 1.0 - min_jerk((t - RETURN[0]) / (RETURN[1] - RETURN[0]))


def fast_wave(
    rate: float = 100.0,
    duration: float = 10.0,
    seed: int = 0,
    noise: float = 0.002,
    skeleton: OperatorSkeleton | None = None,
) -> PoseRecording:
    sk = skeleton or OperatorSkeleton()
    rng = np.random.default_rng(seed)
    times = np.arange(int(round(duration * rate)) + 1) / rate
    frames, names = [], None
    for t in times:
        s = _phase(t)
        upper = {
            "left": slerp(NEUTRAL_UPPER["left"], REACH_UPPER_LEFT, s),
            "right": slerp(NEUTRAL_UPPER["right"], WAVE_UPPER_RIGHT, s),
        }
        fore = {
            "left": slerp(NEUTRAL_FORE["left"], REACH_FORE_LEFT, s),
            "right": slerp(NEUTRAL_FORE["right"], WAVE_FORE_RIGHT, s),
        }
        if WAVE[0] <= t <= WAVE[1]:
            envelope = min_jerk((t - WAVE[0]) / 0.25) * min_jerk((WAVE[1] - t) / 0.25)
            th = 0.6 * envelope * np.sin(2 * np.pi * 2.5 * (t - WAVE[0]))
            # swing about the forearm-up pose, in the frontal (y-z) plane
            fore["right"] = unit([WAVE_FORE_RIGHT[0], -np.sin(th), np.cos(th)])
        hand = {
            "left": slerp(NEUTRAL_HAND["left"], fore["left"], s),
            "right": slerp(NEUTRAL_HAND["right"], fore["right"], s),
        }
        yaw = 0.15 * np.sin(np.pi * min(max((t - REACH[0]) / (RETURN[1] - REACH[0]), 0.0), 1.0))
        pose = sk.pose(upper, fore, hand, yaw=yaw, time=float(t))
        names = pose.names
        frames.append(pose.positions + rng.normal(0.0, noise, pose.positions.shape))
    return PoseRecording.create(times, names, np.array(frames), source="fast_wave()")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m top_teleop.sample_motion", description="write the fast-wave recording")
    ap.add_argument("--out", default="bags/teleop/fast_wave.npz", help=".npz or .csv path")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rec = fast_wave(seed=args.seed)
    (rec.save_csv if args.out.endswith(".csv") else rec.save_npz)(args.out)
    print(f"wrote {args.out}: {rec.times.size} frames, {len(rec.names)} keypoints, {rec.duration:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
