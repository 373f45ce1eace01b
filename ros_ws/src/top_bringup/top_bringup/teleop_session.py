"""The scripted teleoperation session (`top teleop-session`): the recorded operator motion
bags/teleop/fast_wave.npz played through the whole teleop graph, once with TOP and once at fixed
dt 0.01, each recorded to a bag; then the bags are read back and compared:

- dt during the operator's fast part against the slow parts (TOP should slow the fast wave);
- the robot standing throughout (/sim/status fallen never set);
- the lag behind the operator (/top/target.lag) against its bound (max_lag).

Two pacings (``PACINGS``): "lockstep" (the sim waits for the controllers, the operator file is
paced by /clock: the result is the algorithm's, whatever this machine's load) and "realtime" (the
sim on the wall clock, the operator on a steady timer, as with a live operator: the result also
says whether this machine keeps the 50 Hz deadlines; see deadline_misses).

``analyze(bag)`` is pure (rosbags only) and is what the tests call on a recorded session.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from top_ros.conversions import stamp_to_ns

FAST_PART = (4.0, 6.0)  # s of operator time: the fast wave of bags/teleop/fast_wave.npz
PACINGS = ("lockstep", "realtime")
MODES = (("top", ["--mode", "top"]), ("fixed:0.01", ["--mode", "fixed", "--fixed-dt", "0.01"]))


def session_label(mode: str, pacing: str) -> str:
    return mode if pacing == "lockstep" else f"{mode} realtime"


def read_topic(bag: str, topic: str) -> list:
    """Every message of ``topic`` in a rosbag2 bag, deserialised, in order."""
    from rosbags.rosbag2 import Reader

    from top_core.errors import BagError
    from top_motion.bagio import ensure_type, typestore

    store = typestore()
    path = Path(bag)
    if not (path / "metadata.yaml").is_file():
        raise BagError(f"bag {bag}: no metadata.yaml: not a finished rosbag2 bag")
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise BagError(f"bag {bag}: topic {topic} missing; topics: {sorted({c.topic for c in reader.connections})}")
        ensure_type(store, conns[0].msgtype)
        return [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]


def analyze(bag: str, max_lag: float, fast_part: tuple[float, float] = FAST_PART) -> dict:
    """Figures of one recorded session (see the module docstring)."""
    targets = read_topic(bag, "/top/target")
    status = read_topic(bag, "/sim/status")
    live = [m for m in targets if m.source_id]
    if not live:
        raise ValueError(f"bag {bag}: no /top/target that follows the operator (the session never started)")
    # operator (source) time of each target: the playhead; the robot's own clock: its stamp
    play = np.array([m.playhead for m in live])
    dt = np.array([m.applied_dt for m in live])
    lag = np.array([m.lag for m in live])
    fast = (play >= fast_part[0]) & (play <= fast_part[1])
    slow = ~fast
    fell_at = next((s.sim_time for s in status if s.fallen), None)
    fell = fell_at is not None
    before_fall = np.array([stamp_to_ns(m.header.stamp) * 1e-9 <= fell_at for m in live]) if fell else None
    return {
        "bag": bag, "ticks": len(live), "playhead_end": float(play.max()),
        "dt_fast_mean": float(dt[fast].mean()) if fast.any() else float("nan"),
        "dt_fast_max": float(dt[fast].max()) if fast.any() else float("nan"),
        "dt_slow_mean": float(dt[slow].mean()) if slow.any() else float("nan"),
        "share_dt_above_0.01_fast": float(np.mean(dt[fast] > 0.0101)) if fast.any() else float("nan"),
        "lag_max": float(lag.max()), "max_lag": max_lag, "lag_within_bound": bool(lag.max() <= max_lag + 0.05),
        "stood_throughout": not fell, "fell_at_sim_time": fell_at,
        # operator time being executed when the robot fell (the playhead of the last target before it)
        "fell_at_operator_time": (float(play[before_fall][-1]) if fell and before_fall.any() else None),
        "deadline_misses": int(status[-1].deadline_misses) if status else -1,
        "control_ticks": int(status[-1].control_ticks) if status else -1,
    }


def run(out: str, source: str, max_lag: float = 1.0, pacings: tuple[str, ...] = PACINGS) -> dict:
    """Every mode x pacing through `top teleop`, then their analysis (``<out>/session.json``, ``.md``)."""
    bad = [p for p in pacings if p not in PACINGS]
    if bad or not pacings:
        from top_core.errors import UnknownNameError

        raise UnknownNameError("pacing", ",".join(bad) or "(none)", PACINGS)
    results, bags = {}, {}
    for pacing in pacings:
        for mode, args in MODES:
            label = session_label(mode, pacing)
            bag = os.path.join(out, "bag_" + label.replace(":", "_").replace(" ", "_"))
            new = f"{bag}.new"  # a previous session's bag is replaced only once every new one is complete
            if os.path.exists(new):
                shutil.rmtree(new)
            cmd = [sys.executable, "-m", "top_bringup.cli", "teleop", "--source", source, "--max-lag", str(max_lag),
                   "--record", new, *args, *(["--lockstep"] if pacing == "lockstep" else [])]
            print(f"[teleop-session] {label}: {' '.join(cmd[2:])}", flush=True)
            code = subprocess.call(cmd)
            if code != 0:
                raise RuntimeError(f"the {label} teleop session exited with code {code}")
            results[label] = {**analyze(new, max_lag), "pacing": pacing}
            bags[label] = (new, bag)
    for label, (new, bag) in bags.items():
        if os.path.exists(bag):
            shutil.rmtree(bag)
        os.replace(new, bag)
        results[label]["bag"] = bag
    write_tables(out, results)
    return results


def write_tables(out: str, results: dict) -> str:
    """``<out>/session.json`` and ``<out>/session.md`` from the analyses of the sessions."""
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "session.json"), "w", encoding="utf-8") as f:
        json.dump(results, f, indent=1)
    rows = ["| session | ticks | dt fast part mean / max (s) | dt elsewhere mean (s) | share dt > 0.01 in fast part "
            "| max lag (s) / bound | stood throughout (fall at operator time) | deadline misses |",
            "|---|---|---|---|---|---|---|---|"]
    for label, r in results.items():
        fell = "yes" if r["stood_throughout"] else f"no ({r['fell_at_operator_time']:.2f} s)"
        rows.append(f"| {label} | {r['ticks']} | {r['dt_fast_mean']:.4f} / {r['dt_fast_max']:.4f} | "
                    f"{r['dt_slow_mean']:.4f} | {100 * r['share_dt_above_0.01_fast']:.0f} % | "
                    f"{r['lag_max']:.2f} / {r['max_lag']:.1f} | {fell} | "
                    f"{r['deadline_misses']}/{r['control_ticks']} |")
    table = "\n".join(rows)
    with open(os.path.join(out, "session.md"), "w", encoding="utf-8") as f:
        f.write(table + "\n")
    print(table)
    return table
