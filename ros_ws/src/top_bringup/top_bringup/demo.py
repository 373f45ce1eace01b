"""`top demo` / `make demo`: the main job. The full graph runs headless on the committed demo bag
(set T) once per controller, and the demo prints a side-by-side table and writes a run folder
(metrics, recorded bags, plots; a short video with video=True).

Controllers: the default controller (``top_bringup.controllers.DEFAULT_CONTROLLER``, the best of
the committed results), TOP when the default is another one, and fixed dt 0.01 (the original
timing); without a trained TOP, fixed dt 0.05 against 0.01, and the demo says so.
"""

from __future__ import annotations

import datetime
import json
import os
from dataclasses import asdict

from top_core.robots import get_robot


def _models(root: str) -> tuple[list[str], str, str]:
    from top_bringup.controllers import DEFAULT_CONTROLLER

    lower = os.path.join(root, "models", "lower_body")
    if not os.path.isfile(os.path.join(lower, "policy.onnx")):
        lower = os.path.join(root, "models", "lower_body_no_prior")
    top = os.path.join(root, "models", "top")
    if os.path.isfile(os.path.join(top, "policy.onnx")):
        return list(dict.fromkeys([DEFAULT_CONTROLLER, "top", "fixed:0.01"])), lower, ""
    return ["fixed:0.05", "fixed:0.01"], lower, "TOP is not trained yet: comparing fixed dt 0.05 with 0.01"


def first_seconds(clip, seconds: float | None):
    """``clip`` cut to its first ``seconds`` of source motion (the whole clip for None)."""
    if seconds is None:
        return clip
    from dataclasses import replace

    from top_core.config import check_range

    check_range("demo seconds", seconds, 0.02, float("inf"))
    n = min(clip.frames, int(round(seconds / clip.dt)) + 1)
    return replace(clip, positions=clip.positions[:n], velocities=clip.velocities[:n])


def run(out_root: str = "runs/demo", clip_index: int = 0, video: bool = False, seconds: float | None = None) -> dict:
    from top_bringup.graph_eval import run_clip_graph
    from top_motion.bag import load_clips
    from top_policies.evaluation.metrics import COLUMNS, episode_metrics
    from top_policies.evaluation.runner import STIFF_STANCE, ControllerSpec

    root = os.environ.get("TOP_ROOT", ".")
    robot = get_robot()
    controllers, lower, notice = _models(root)
    if not os.path.isfile(os.path.join(lower, "policy.onnx")):
        raise FileNotFoundError(f"no lower-body policy under {root}/models: train one with `top train lower`")
    clip = first_seconds(load_clips(os.path.join(root, "bags", "demo_T"))[clip_index], seconds)
    out = os.path.abspath(os.path.join(out_root, datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%S")))
    os.makedirs(out, exist_ok=True)
    if notice:
        print(f"[demo] note: {notice}")
    print(
        f"[demo] clip {clip.source_id} ({(clip.positions.shape[0] - 1) * 0.01:.1f} s of source motion); "
        f"outputs in {out}"
    )
    logs, rows = {}, {}
    for text in controllers:
        spec = ControllerSpec.parse(
            text,
            lower_dir=lower,
            top_dir=os.path.join(root, "models", "top"),
            encoder_dir=os.path.join(root, "models", "vae"),
        )
        tag = text.replace(":", "_")
        legs = "the stiff stance" if spec.lower == STIFF_STANCE else os.path.relpath(spec.lower_dir, root)
        print(f"[demo] running the graph with {text} (lower body: {legs}) ...", flush=True)
        log = run_clip_graph(
            spec,
            clip,
            record=os.path.join(out, f"bag_{tag}"),
            video=os.path.join(out, f"video_{tag}.mp4") if video else None,
        )
        logs[text] = log
        rows[text] = episode_metrics(log, robot.upper_indices, robot.leg_indices)
    keys = [
        ("success", "success"),
        ("time_cost", "time cost (s)"),
        ("e_jpe_upper", "E_jpe upper (rad)"),
        ("e_g", "E_g"),
        ("zml_mean", "ZML d mean (m)"),
        ("zml_min", "ZML d min (m)"),
    ]
    fmt = {k: f for k, _, f in COLUMNS}
    lines = ["| metric | " + " | ".join(controllers) + " |", "|---" * (len(controllers) + 1) + "|"]
    for k, label in keys:
        vals = [
            str(bool(getattr(rows[c], k))) if k == "success" else fmt[k].format(getattr(rows[c], k))
            for c in controllers
        ]
        lines.append(f"| {label} | " + " | ".join(vals) + " |")
    table = "\n".join(lines)
    with open(os.path.join(out, "metrics.json"), "w", encoding="utf-8") as f:
        json.dump(
            {
                "clip": clip.source_id,
                "lower_policy": lower,
                "notice": notice,
                "metrics": {c: asdict(r) for c, r in rows.items()},
            },
            f,
            indent=1,
        )
    with open(os.path.join(out, "table.md"), "w", encoding="utf-8") as f:
        f.write(table + "\n")
    from top_policies.evaluation.plots import timeseries

    timeseries(logs, robot.upper_indices, os.path.join(out, "timeseries.png"), f"demo: {clip.source_id}")
    print("\n" + table + f"\n\n[demo] run folder: {out} (metrics.json, table.md, timeseries.png, bag_*, video_*.mp4)")
    return {"out": out, "rows": rows}
