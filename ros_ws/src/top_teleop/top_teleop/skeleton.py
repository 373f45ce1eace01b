"""A nominal operator skeleton that builds full keypoint poses from arm directions (no rclpy).

Used by the keyboard mode (hand targets -> a plausible operator pose), by the sample
recording generator, and by tests. Frame and names: top_teleop.keypoints (operator frame:
pelvis origin, x forward, y left, z up, m).

An arm is three unit directions in the operator's torso frame (yaw about z by ``yaw``):
upper arm (shoulder -> elbow), forearm (elbow -> wrist), hand (wrist -> hand).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from top_teleop.keypoints import SIDES, Pose, make_pose


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    if not n > 1e-9:
        raise ValueError(f"direction {v.tolist()} has no length")
    return v / n


# Neutral (calibration) pose: arms hanging, slightly away from the body, like the G1's rest pose.
NEUTRAL_UPPER = {"left": unit([-0.1, 0.4, -1.0]), "right": unit([-0.1, -0.4, -1.0])}
NEUTRAL_FORE = {"left": unit([0.0, 0.2, -1.0]), "right": unit([0.0, -0.2, -1.0])}
NEUTRAL_HAND = {"left": unit([0.05, 0.2, -1.0]), "right": unit([0.05, -0.2, -1.0])}


@dataclass(frozen=True)
class OperatorSkeleton:
    """Segment lengths (m) of a nominal adult operator."""

    shoulder_width: float = 0.38  # between the shoulder joints
    shoulder_height: float = 0.48  # above the pelvis
    spine3_height: float = 0.30
    neck_height: float = 0.54
    head_height: float = 0.68
    upper_arm: float = 0.29
    forearm: float = 0.26
    hand: float = 0.09

    def shoulder(self, side: str, yaw: float = 0.0) -> np.ndarray:
        y = 0.5 * self.shoulder_width * (1.0 if side == "left" else -1.0)
        return rot_z(yaw) @ np.array([0.0, y, self.shoulder_height])

    def pose(self, upper: dict, fore: dict, hand: dict, *, yaw: float = 0.0, time: float = 0.0) -> Pose:
        """Full pose from per-side unit directions (torso frame), torso yaw ``yaw`` (rad)."""
        r = rot_z(yaw)
        names = ["pelvis", "spine3", "neck", "head"]
        pts = [
            np.zeros(3),
            r @ [0.0, 0.0, self.spine3_height],
            r @ [0.0, 0.0, self.neck_height],
            r @ [0.02, 0.0, self.head_height],
        ]
        for side in SIDES:
            s = self.shoulder(side, yaw)
            e = s + self.upper_arm * (r @ unit(upper[side]))
            w = e + self.forearm * (r @ unit(fore[side]))
            h = w + self.hand * (r @ unit(hand[side]))
            names += [f"{side}_shoulder", f"{side}_elbow", f"{side}_wrist", f"{side}_hand"]
            pts += [s, e, w, h]
        return make_pose(names, np.array(pts), time=time)

    def neutral(self, time: float = 0.0) -> Pose:
        return self.pose(NEUTRAL_UPPER, NEUTRAL_FORE, NEUTRAL_HAND, time=time)

    def elbow_for(self, side: str, wrist: np.ndarray, yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(elbow, reachable wrist) for a wrist target (operator frame): two-link IK, elbow down and out.

        The wrist is pulled onto the reachable shell when the target is too far or too close.
        """
        s = self.shoulder(side, yaw)
        a, b = self.upper_arm, self.forearm
        d = np.asarray(wrist, dtype=np.float64) - s
        n = np.linalg.norm(d)
        lo, hi = abs(a - b) + 0.02, (a + b) * 0.995
        dhat = d / n if n > 1e-9 else np.array([0.0, 0.0, -1.0])
        n = min(max(n, lo), hi)
        along = (a * a - b * b + n * n) / (2 * n)
        h = np.sqrt(max(a * a - along * along, 0.0))
        hint = rot_z(yaw) @ np.array([-0.2, 0.5 if side == "left" else -0.5, -1.0])
        perp = hint - dhat * (hint @ dhat)
        if np.linalg.norm(perp) < 1e-6:
            perp = rot_z(yaw) @ np.array([-1.0, 0.0, 0.0])
            perp = perp - dhat * (perp @ dhat)
        perp /= np.linalg.norm(perp)
        return s + along * dhat + h * perp, s + n * dhat

    def pose_from_wrists(self, wrists: dict, hand_dirs: dict, *, yaw: float = 0.0, time: float = 0.0) -> Pose:
        """Pose whose wrists are at ``wrists[side]`` (operator frame, pulled into reach)."""
        r = rot_z(yaw)
        upper, fore = {}, {}
        for side in SIDES:
            e, w = self.elbow_for(side, wrists[side], yaw)
            s = self.shoulder(side, yaw)
            upper[side] = r.T @ unit(e - s)
            fore[side] = r.T @ unit(w - e)
        return self.pose(upper, fore, hand_dirs, yaw=yaw, time=time)
