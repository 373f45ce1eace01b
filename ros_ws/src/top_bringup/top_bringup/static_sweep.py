"""`top static-sweep`: hold every keypose of the training sets, the reference at rest.

    top static-sweep --controller fixed:0.01 --controller stiff_stance+fixed:0.01 \\
        --dataset cache/datasets/T_train --dataset cache/datasets/R_train --max-poses 60 \\
        --out docs/results/static_sweep

Each keypose (a rest stretch of a clip) is reached by a quasi-static move and held for 5 s
(:mod:`top_policies.evaluation.static_poses`), in the fast evaluator on the graph's physics.
Writes ``<out>/static_sweep.json`` (every pose's row, the settings) and ``<out>/static_sweep.md``
(per controller and set: poses held, and the reason of each fall).
"""

from __future__ import annotations

import argparse
import os
import time


def _set_name(path: str) -> str:
    return os.path.basename(os.path.normpath(path))


def run(
    controllers: list[str],
    datasets: list[str],
    max_poses: int,
    out: str,
    ramp_speed: float = 0.5,
    hold: float = 5.0,
    dirs: dict | None = None,
    progress: bool = True,
) -> dict:
    from top_core.centroidal import CentroidalModel
    from top_core.robots import get_robot
    from top_motion.bag import load_clips
    from top_policies.evaluation.runner import ControllerSpec, Evaluator, default_dirs
    from top_policies.evaluation.static_poses import SaturationMeter, every_kth, keyposes, summary, sweep

    robot = get_robot()
    upper = list(robot.upper_joint_names)
    start = robot.default_positions[robot.upper_indices]
    dirs = dirs or default_dirs()
    specs = [ControllerSpec.parse(c, **dirs) for c in controllers]  # refuses a bad name before any work
    model = CentroidalModel(robot)

    def margin(q):
        return model.margin(model.com(q)[:2])

    poses = {}
    for path in datasets:
        found = keyposes(load_clips(path), upper)
        poses[_set_name(path)] = (every_kth(found, max_poses), len(found))
    doc = {
        "command": "top static-sweep",
        "controllers": controllers,
        "datasets": {_set_name(p): p for p in datasets},
        "max_poses": max_poses,
        "ramp_speed": ramp_speed,
        "hold_s": hold,
        "keyposes_found": {k: n for k, (_, n) in poses.items()},
        "results": {},
    }
    for text, spec in zip(controllers, specs, strict=True):
        ev = Evaluator(spec)
        doc["results"][text] = {}
        for name, (chosen, _) in poses.items():
            t0 = time.time()

            def report(i, row, name=name, text=text, n=len(chosen)):
                if progress:
                    state = "held" if row["held"] else f"FELL at {row['fell_at']:.2f} s ({row['reason']})"
                    print(
                        f"[static {name}] {text} {i + 1}/{n} {row['source_id']}@{row['time']:.2f}: {state}", flush=True
                    )

            rows = sweep(
                lambda clip, on_tick, ev=ev: ev.run_clip(clip, max_time=clip.duration + 2.0, on_tick=on_tick),
                chosen,
                start,
                upper,
                margin,
                lambda: SaturationMeter(robot.leg_indices, robot.torque_limits),
                ramp_speed,
                hold,
                report,
            )
            doc["results"][text][name] = {"summary": summary(rows), "wall_s": round(time.time() - t0, 1), "rows": rows}
    write(doc, out)
    return doc


def markdown(doc: dict) -> str:
    lines = [
        f"Static-pose sweep: each keypose reached with no joint faster than {doc['ramp_speed']} rad/s, "
        f"then held {doc['hold_s']:g} s at rest (`top static-sweep`).",
        "",
        "| controller | set | poses (of found) | held | outside the feet | torque limit | control |",
        "|---|---|---|---|---|---|---|",
    ]
    for text, sets in doc["results"].items():
        for name, r in sets.items():
            s = r["summary"]
            why = s["reasons"]
            lines.append(
                f"| {text} | {name} | {s['poses']} (of {doc['keyposes_found'][name]}) | "
                f"{s['held']} ({100 * s['held_share']:.1f} %) | {why['outside_support']} | "
                f"{why['torque_limit']} | {why['control']} |"
            )
    lines += [
        "",
        "Why a pose fell: *outside the feet*, its centre of mass with the legs at the stance is outside "
        "the support polygon (holding the legs cannot work); *torque limit*, a leg joint sat at its limit "
        "on more than 5 % of the ticks before the fall; *control*, neither (the controller could have "
        "held it). Poses whose centre of mass is outside the feet, of every pose tried: "
        + ", ".join(
            f"{name} {r['summary']['outside_support_poses']}" for name, r in next(iter(doc["results"].values())).items()
        )
        + ".",
    ]
    return "\n".join(lines) + "\n"


def write(doc: dict, out: str) -> None:
    """``<out>/static_sweep.json`` (atomically) and ``<out>/static_sweep.md``."""
    from top_policies.model_metadata import write_json

    os.makedirs(out, exist_ok=True)
    write_json(os.path.join(out, "static_sweep.json"), doc, indent=1)
    with open(os.path.join(out, "static_sweep.md"), "w", encoding="utf-8") as f:
        f.write(markdown(doc))


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--controller", action="append", required=True, help="controller (as in top eval); repeatable")
    ap.add_argument("--dataset", action="append", required=True, help="a bag of clips (e.g. a training split)")
    ap.add_argument("--max-poses", type=int, default=60, help="keyposes per dataset, spread evenly (0: all)")
    ap.add_argument("--ramp-speed", type=float, default=0.5, help="fastest joint on the way to a pose (rad/s)")
    ap.add_argument("--hold", type=float, default=5.0, help="s held at rest")
    ap.add_argument("--out", default="runs/static_sweep", help="writes OUT/static_sweep.json and .md")


def register(subparsers) -> None:
    p = subparsers.add_parser("static-sweep", help="hold every keypose of the training sets, the reference at rest")
    add_arguments(p)
    p.set_defaults(func=cmd)


def cmd(args) -> int:
    from top_core.errors import ConfigError

    if args.max_poses < 0:
        raise ConfigError(f"--max-poses {args.max_poses}: expected >= 0 (0: every keypose)")
    for path in args.dataset:
        if not os.path.exists(path):
            raise ConfigError(f"--dataset {path!r}: no such bag (generate it: top dataset generate ...)")
    doc = run(args.controller, args.dataset, args.max_poses, args.out, args.ramp_speed, args.hold)
    print(markdown(doc))
    print(f"[static-sweep] wrote {args.out}/static_sweep.json and .md")
    return 0
