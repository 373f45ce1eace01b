"""`top eval`: run clips of the committed evaluation bags and write the paper's table.

    top eval --set M --controller fixed:0.01 --controller fixed:0.05 --episodes 20 --out runs/eval_M

Writes ``<out>/metrics.json`` (per-episode and aggregated metrics, the resolved settings) and
``<out>/table.md``.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import asdict

from top_policies.evaluation.metrics import aggregate, episode_metrics, markdown_table
from top_policies.model_metadata import write_json


def eval_bag(set_name: str) -> str:
    root = os.environ.get("TOP_ROOT", ".")
    return os.path.join(root, "bags", f"eval_{set_name}")


def evaluate(
    set_name: str,
    text: str,
    clips: list,
    dirs: dict,
    max_time: float = 200.0,
    graph: bool = False,
    progress: bool = True,
    payload_kg: float = 0.0,
    push_mps: float = 0.0,
) -> tuple[dict, list[dict]]:
    """One controller over ``clips``: (aggregated metrics, per-episode metrics). ``payload_kg``:
    a mass rigidly held at each hand (fast mode only), none of which any policy was told of.
    ``push_mps``: one base push of that speed per clip at a random time (fast mode only)."""
    from top_core.errors import ConfigError
    from top_core.robots import get_robot
    from top_policies.evaluation.runner import ControllerSpec, Evaluator
    from top_sim_bridge.config import SimConfig

    robot = get_robot()
    spec = ControllerSpec.parse(text, **dirs)
    if graph and payload_kg:
        raise ConfigError(f"payload {payload_kg} kg: payloads are evaluated in fast mode only (drop --graph)")
    if graph and push_mps:
        raise ConfigError(f"push {push_mps} m/s: pushes are evaluated in fast mode only (drop --graph)")
    if graph and spec.top_encoder_swap:
        raise ConfigError("--swap-top-encoder: the encoder swap is evaluated in fast mode only (drop --graph)")
    if graph:
        from top_bringup.graph_eval import run_clip_graph

        def episode(clip):
            return run_clip_graph(spec, clip, max_time=max_time)
    else:
        ev = Evaluator(spec, SimConfig(payload_kg=payload_kg), push_mps=push_mps)

        def episode(clip):
            return ev.run_clip(clip, max_time=max_time)

    rows = []
    t0 = time.time()
    for i, clip in enumerate(clips):
        m = episode_metrics(episode(clip), robot.upper_indices, robot.leg_indices)
        rows.append(m)
        if progress:
            print(
                f"[eval {set_name}] {text:12s} {i + 1}/{len(clips)} {clip.source_id}: "
                f"{'ok  ' if m.success else 'FELL'} time {m.time_cost:5.1f} s  E_jpe {m.e_jpe_upper:.4f}",
                flush=True,
            )
    return summarise(rows, clips, round(time.time() - t0, 1)), [asdict(r) for r in rows]


def summarise(rows: list, clips: list, wall_s: float | None) -> dict:
    """Aggregated metrics of per-episode ``rows`` (EpisodeMetrics) over ``clips``, with the
    minutes of source motion and the wall time they took (None: not measured)."""
    agg = aggregate(rows)
    agg["source_minutes"] = round(source_minutes(clips), 2)
    agg["wall_s"] = wall_s
    return agg


def source_minutes(clips) -> float:
    return sum((c.positions.shape[0] - 1) * 0.01 for c in clips) / 60.0


def write_results(
    out: str,
    set_name: str,
    bag: str,
    clips: list,
    results: dict,
    per_episode: dict,
    dirs: dict,
    graph: bool = False,
    notes: tuple[str, ...] = (),
    payload_kg: float = 0.0,
    push_mps: float = 0.0,
) -> dict:
    """``<out>/metrics.json`` (written atomically) and ``<out>/table.md``."""
    os.makedirs(out, exist_ok=True)
    minutes = source_minutes(clips)
    doc = {
        "set": set_name,
        "bag": bag,
        "episodes": len(clips),
        "source_minutes": minutes,
        "controllers": list(results),
        "results": results,
        "per_episode": per_episode,
        "mode": "graph (ROS nodes, lockstep)" if graph else "fast (in-process)",
        "sim": "sim_bridge Simulator, 2 ms physics, torque PD",
        "payload_kg": payload_kg,
        "push_mps": push_mps,
        "dirs": dirs,
        "notes": list(notes),
    }
    write_json(os.path.join(out, "metrics.json"), doc, indent=1)
    load = (f", {payload_kg:g} kg at each hand" if payload_kg else "") + (
        f", one {push_mps:g} m/s base push per clip" if push_mps else ""
    )
    table = markdown_table(results, f"set {set_name}: {len(clips)} clips, {minutes:.1f} min of source motion{load}")
    if notes:
        table += "\n\n" + "\n".join(f"- {n}" for n in notes)
    with open(os.path.join(out, "table.md"), "w", encoding="utf-8") as f:
        f.write(table + "\n")
    return doc


def run(
    set_name: str,
    controllers: list[str],
    episodes: int,
    out: str,
    dirs: dict | None = None,
    max_time: float = 200.0,
    bag: str | None = None,
    progress: bool = True,
    graph: bool = False,
    payload_kg: float = 0.0,
    push_mps: float = 0.0,
) -> dict:
    from top_motion.bag import load_clips
    from top_policies.evaluation.runner import default_dirs

    dirs = dirs or default_dirs()
    bag = bag or eval_bag(set_name)
    clips = load_clips(bag)[:episodes]
    results, per_episode = {}, {}
    for text in controllers:
        results[text], per_episode[text] = evaluate(
            set_name, text, clips, dirs, max_time, graph, progress, payload_kg, push_mps
        )
    return write_results(
        out, set_name, bag, clips, results, per_episode, dirs, graph, payload_kg=payload_kg, push_mps=push_mps
    )


def register(subparsers) -> None:
    from top_policies.evaluation.runner import CONTROLLER_FORMS

    p = subparsers.add_parser("eval", help="evaluate controllers on the committed evaluation bags")
    p.add_argument("--set", choices=("M", "T"), help="evaluation bag bags/eval_<set> (with --bag: only a label)")
    p.add_argument(
        "--controller",
        action="append",
        required=True,
        help="one of: {} (repeatable)".format(CONTROLLER_FORMS.replace("%", "%%")),
    )
    p.add_argument("--episodes", type=int, default=40, help="clips (of up to 15 s) to run")
    p.add_argument("--out", default="")
    p.add_argument("--bag", default=None, help="another motion bag instead of bags/eval_<set>")
    p.add_argument("--max-time", type=float, default=200.0, help="sim seconds per clip at most")
    p.add_argument("--graph", action="store_true", help="run each clip through the ROS node graph (lockstep)")
    p.add_argument(
        "--payload",
        type=float,
        default=0.0,
        metavar="KG",
        help="mass held at each hand (0-10 kg; fast mode), unknown to every policy",
    )
    p.add_argument(
        "--push",
        type=float,
        default=0.0,
        metavar="MPS",
        help="one base push of MPS m/s per clip, at a random time and heading drawn from its id (0-5; fast mode)",
    )
    p.add_argument("--lower", default=None, help="lower-body policy folder (default models/lower_body)")
    p.add_argument("--top", default=None, help="TOP policy folder (default models/top)")
    p.add_argument("--encoder", default=None, help="VAE folder (default models/vae)")
    p.add_argument(
        "--swap-top-encoder",
        action="store_true",
        help="feed TOP the z of --encoder though it was trained on another encoder's (the paper's encoder swap)",
    )
    p.set_defaults(func=_cmd)


def _cmd(a) -> int:
    from top_core.errors import ConfigError
    from top_policies.evaluation.runner import default_dirs

    if not a.set and not a.bag:
        raise ConfigError("give --set M|T (an evaluation bag) or --bag PATH (any motion bag)")
    label = a.set or os.path.basename(os.path.normpath(a.bag))

    dirs = default_dirs()
    for key, value in (("lower_dir", a.lower), ("top_dir", a.top), ("encoder_dir", a.encoder)):
        if value:
            dirs[key] = os.path.abspath(value)
    if a.swap_top_encoder:
        dirs["top_encoder_swap"] = True
    doc = run(
        label,
        a.controller,
        a.episodes,
        a.out or f"runs/eval_{label}",
        dirs=dirs,
        max_time=a.max_time,
        bag=a.bag,
        graph=a.graph,
        payload_kg=a.payload,
        push_mps=a.push,
    )
    note = (
        f" (the bag has {doc['episodes']} clip(s); --episodes {a.episodes} asked for more)"
        if doc["episodes"] < a.episodes
        else ""
    )
    print(f"[eval] {doc['episodes']} clip(s) of {doc['bag']} ran{note}; {a.out or f'runs/eval_{label}'}/table.md")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="top eval")
    sub = ap.add_subparsers(dest="cmd")
    register(sub)
    args = ap.parse_args(["eval", *(argv or [])])
    return args.func(args)
