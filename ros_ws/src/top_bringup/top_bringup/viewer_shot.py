"""Screenshot of MuJoCo's viewer during a teleop session, on a virtual display (no desktop needed):

    python -m top_bringup.viewer_shot --out docs/figures/viewer_teleop.png

runs ``top teleop --source file:bags/teleop/fast_wave.npz --lockstep --viewer`` under Xvfb,
saves the window ``--after`` seconds of wall time after it starts following the simulation,
waits for the session to end, and prints its summary (also written beside the PNG). With
``--compare`` the same session also runs without the viewer: the lockstep results must match
(the viewer only watches), and the two wall times say what the viewer costs the graph.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from top_bringup.xdisplay import screenshot, virtual_display

DEFAULT_SOURCE = "file:bags/teleop/fast_wave.npz"


def robot_pixels(img: np.ndarray) -> int:
    """Pixels of the G1's grey-silver shell: bright and unsaturated, unlike the viewer's blue floor
    and sky (and the black of an empty screen)."""
    rgb = np.asarray(img, dtype=float)
    return int(((rgb.max(axis=2) - rgb.min(axis=2) < 25) & (rgb.mean(axis=2) > 90)).sum())


def crop_to_window(img: np.ndarray) -> np.ndarray:
    """The non-black bounding box of a screenshot (the viewer's window on an empty screen)."""
    lit = np.asarray(img).max(axis=2) > 0
    rows, cols = np.flatnonzero(lit.any(axis=1)), np.flatnonzero(lit.any(axis=0))
    if rows.size == 0:
        return img
    return img[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]


def _session(source: str, viewer: bool, record: str, env: dict, timeout: float, on_tick=None) -> tuple[int, float]:
    cmd = [sys.executable, "-m", "top_bringup.cli", "teleop", "--source", source, "--lockstep", "--record", record]
    if viewer:
        cmd.append("--viewer")
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, env=env)
    try:
        while proc.poll() is None:
            if time.monotonic() - t0 > timeout:
                proc.terminate()
                proc.wait(timeout=30)
                raise TimeoutError(f"the teleop session did not end within {timeout:.0f} s")
            if on_tick is not None:
                on_tick(time.monotonic() - t0)
            time.sleep(0.2)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, time.monotonic() - t0


def _summary(tmp: str, name: str, rc: int, wall: float) -> dict:
    """What a session's session.json says about the run (lockstep: the same with or without a
    viewer, which only watches) and the wall time it took (what the viewer costs)."""
    with open(os.path.join(tmp, name, "session.json"), encoding="utf-8") as f:
        summary = json.load(f)
    keys = ("stood_throughout", "state_hash_at_end_of_motion", "ticks", "dt_mean", "deadline_misses")
    return {"exit_code": rc, "wall_s": round(wall, 1), **{k: summary.get(k) for k in keys}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="docs/figures/viewer_teleop.png", help="PNG to write")
    ap.add_argument("--source", default=DEFAULT_SOURCE, help="the teleop source (default: %(default)s)")
    ap.add_argument("--after", type=float, default=5.0, help="wall seconds after the window starts following the sim")
    ap.add_argument("--compare", action="store_true", help="also run the session without the viewer and time both")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds a session may take")
    args = ap.parse_args(argv)
    shot: dict = {}
    with virtual_display() as display, tempfile.TemporaryDirectory(prefix="viewer_shot_") as tmp:
        env = dict(os.environ, DISPLAY=display)

        def take(elapsed: float) -> None:
            # the window first shows the model as loaded, before the graph has started; the
            # shot is taken --after seconds past the first frame that differs from that one
            if "path" in shot:
                return
            img = np.asarray(screenshot(display))
            if "first" not in shot:
                if robot_pixels(img) > 3000:
                    shot["first"] = img
                return
            if "moving_at" not in shot:
                if (np.abs(img.astype(float) - shot["first"]).max(axis=2) > 40).sum() > 500:
                    shot["moving_at"] = round(elapsed, 1)
                return
            if elapsed >= shot["moving_at"] + args.after:
                from PIL import Image

                os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
                Image.fromarray(crop_to_window(img)).save(args.out)
                del shot["first"]
                shot.update(path=args.out, at_s=round(elapsed, 1), robot_pixels=robot_pixels(img))

        rc, wall = _session(args.source, True, os.path.join(tmp, "with_viewer"), env, args.timeout, take)
        shot.pop("first", None)
        result = {"screenshot": shot or None, "with_viewer": _summary(tmp, "with_viewer", rc, wall)}
        if args.compare:
            rc2, wall2 = _session(args.source, False, os.path.join(tmp, "without"), env, args.timeout)
            result["without_viewer"] = _summary(tmp, "without", rc2, wall2)
    text = json.dumps(result, indent=2)
    print(text)
    if "path" in shot:  # the measurements beside the picture they belong to
        with open(os.path.splitext(args.out)[0] + ".json", "w", encoding="utf-8") as f:
            f.write(text + "\n")
    if "path" not in shot:
        print("viewer_shot: the window never showed the robot; no screenshot written", file=sys.stderr)
        return 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
