"""Keyboard teleoperation: jog the operator's hand targets from a terminal (no rclpy).

Keys (one press = one step; the active hand is marked in the status line):

    w / s   forward / back (+x / -x)      a / d   left / right (+y / -y)
    q / e   up / down (+z / -z)           tab     switch hand (left <-> right)
    z / c   turn the torso left / right   + / -   double / halve the step
    r       reset both hands and the torso          x or Esc   quit (terminal app only)

Targets are wrist positions in the operator frame (top_teleop.keypoints). A nominal operator
(top_teleop.skeleton) turns them into a full pose: elbows by two-link IK, hands pointing
forward, wrists kept on the reachable shell. Calibrate with ``calibration_poses()`` (the
skeleton's neutral pose).

Try it without ROS: ``python -m top_teleop.keyboard`` (add ``--print-targets`` for one
parseable line per change, as the tests read it).
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import termios
import tty

import numpy as np

from top_core.errors import ConfigError
from top_teleop.keypoints import SIDES, Pose
from top_teleop.skeleton import OperatorSkeleton, rot_z, unit
from top_teleop.sources import PoseSample

JOG = {"w": (0, +1), "s": (0, -1), "a": (1, +1), "d": (1, -1), "q": (2, +1), "e": (2, -1)}
YAW_STEP = 0.05  # rad per z / c press
STEP_RANGE = (0.005, 0.1)
HELP = "w/s a/d q/e: jog hand | tab: switch hand | z/c: turn | +/-: step | r: reset | x/esc: quit"


class KeyboardJog:
    """Hand targets driven by key presses; ``pose()`` is the operator pose they imply."""

    def __init__(self, skeleton: OperatorSkeleton | None = None, step: float = 0.02):
        if not (STEP_RANGE[0] <= step <= STEP_RANGE[1]):
            raise ConfigError(f"keyboard step={step!r} m is outside {list(STEP_RANGE)}")
        self.skeleton = skeleton or OperatorSkeleton()
        self.initial_step = float(step)
        self.seq = 0
        self.reset()

    def reset(self) -> None:
        sk = self.skeleton
        self.step = self.initial_step
        self.yaw = 0.0
        self.active = "left"
        # Ready pose: upper arms down, forearms forward (elbows at 90 degrees).
        self.targets = {s: sk.shoulder(s) + np.array([sk.forearm, 0.0, -sk.upper_arm]) for s in SIDES}
        self.seq += 1

    def handle(self, key: str) -> str | None:
        """Apply one key; returns what it did, or None for keys without a binding."""
        if key in JOG:
            axis, sign = JOG[key]
            delta = np.zeros(3)
            delta[axis] = sign * self.step
            wanted = self.targets[self.active] + rot_z(self.yaw) @ delta
            _, reachable = self.skeleton.elbow_for(self.active, wanted, self.yaw)
            self.targets[self.active] = reachable
            done = f"{self.active} {'+' if sign > 0 else '-'}{'xyz'[axis]}"
        elif key == "\t":
            self.active = "right" if self.active == "left" else "left"
            done = f"active {self.active}"
        elif key in ("z", "c"):
            turn = YAW_STEP if key == "z" else -YAW_STEP
            r = rot_z(turn)
            self.targets = {s: r @ t for s, t in self.targets.items()}
            self.yaw += turn
            done = f"yaw {self.yaw:+.2f}"
        elif key in ("+", "="):
            self.step = min(self.step * 2.0, STEP_RANGE[1])
            done = f"step {self.step:.3f}"
        elif key == "-":
            self.step = max(self.step / 2.0, STEP_RANGE[0])
            done = f"step {self.step:.3f}"
        elif key == "r":
            self.reset()
            return "reset"
        else:
            return None
        self.seq += 1
        return done

    def pose(self, time: float = 0.0) -> Pose:
        forward = {s: unit([1.0, 0.0, 0.0]) for s in SIDES}
        return self.skeleton.pose_from_wrists(self.targets, forward, yaw=self.yaw, time=time)

    def calibration_poses(self, n: int = 1, period: float = 0.01, start: float = 0.0) -> list[Pose]:
        return [self.skeleton.neutral()]

    def poll(self, now: float) -> PoseSample:
        return PoseSample(self.pose(now), False, self.seq)

    def close(self) -> None:
        pass

    def status_line(self) -> str:
        def fmt(v):
            return ",".join(f"{x:+.3f}" for x in v)

        return (
            f"targets active={self.active} step={self.step:.3f} yaw={self.yaw:+.3f} "
            f"left={fmt(self.targets['left'])} right={fmt(self.targets['right'])}"
        )


_ESCAPES = {"[A": "up", "[B": "down", "[C": "right", "[D": "left"}


class TerminalKeys:
    """Key presses from a terminal in cbreak mode (no echo, no line buffering; Ctrl-C still
    interrupts). Use as a context manager: the terminal is always restored."""

    def __init__(self, stream=None):
        stream = stream if stream is not None else sys.stdin
        try:
            self.fd = stream.fileno()
        except (AttributeError, OSError, ValueError):
            self.fd = -1
        if self.fd < 0 or not os.isatty(self.fd):
            raise ConfigError(
                "keyboard mode needs a terminal, but stdin is not a tty; run the node in a terminal "
                "(ros2 run top_teleop teleop --ros-args -p source:=keyboard) or use source:=udp"
            )
        self._saved = None

    def __enter__(self) -> TerminalKeys:
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        return self

    def __exit__(self, *exc) -> None:
        self.restore()

    def restore(self) -> None:
        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None

    def read(self, timeout: float = 0.0) -> list[str]:
        """Keys pressed since the last call (waits up to ``timeout`` s for the first)."""
        ready, _, _ = select.select([self.fd], [], [], timeout)
        if not ready:
            return []
        text = os.read(self.fd, 1024).decode("utf-8", errors="ignore")
        keys, i = [], 0
        while i < len(text):
            ch = text[i]
            if ch == "\x1b":
                seq = text[i + 1 : i + 3]
                if seq in _ESCAPES:
                    keys.append(_ESCAPES[seq])
                    i += 3
                    continue
                keys.append("esc")
            else:
                keys.append(ch)
            i += 1
        return keys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m top_teleop.keyboard", description=__doc__.split("\n\n")[0])
    ap.add_argument("--print-targets", action="store_true", help="print one parseable targets line per change")
    ap.add_argument("--step", type=float, default=0.02, help="jog step (m)")
    args = ap.parse_args(argv)
    try:
        jog = KeyboardJog(step=args.step)
        keys = TerminalKeys()
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"ready: {HELP}", flush=True)
    print(jog.status_line(), flush=True)
    with keys:
        try:
            while True:
                for k in keys.read(timeout=0.1):
                    if k in ("x", "esc"):
                        print("bye", flush=True)
                        return 0
                    if jog.handle(k) is None:
                        continue
                    if args.print_targets:
                        print(jog.status_line(), flush=True)
                    else:
                        print("\r\x1b[2K" + jog.status_line(), end="", flush=True)
        except KeyboardInterrupt:
            print("bye", flush=True)
            return 0


if __name__ == "__main__":
    raise SystemExit(main())
