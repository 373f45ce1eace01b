"""`top label-timing`: per-clip timing labels of training clips for TOP's supervised term.

    top label-timing --dataset cache/datasets/T_train --lower stiff_stance \\
        --ladder 0.5,0.8,1.0,1.2,1.5,2.0,100 --start 1.5 --workers 2 --out runs/labels/T_train.json

Each clip is played from its first frame in the fast evaluator with the speed-limit re-timer at
the rungs of the ladder (bisection, :mod:`top_policies.top_policy.labels`); its label is the
fastest rung that stands. Only training bags may be labelled: the evaluation bags are refused.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--dataset", action="append", required=True, help="a training bag folder; repeatable")
    ap.add_argument("--lower", default="stiff_stance", help="stiff_stance, or a lower-body policy folder")
    ap.add_argument("--ladder", default="0.5,0.8,1.0,1.2,1.5,2.0,100", help="speed limits V (rad/s), ascending")
    ap.add_argument("--start", type=float, default=1.5, help="the rung tried first")
    ap.add_argument("--clips", type=int, default=0, help="first N clips of each bag (0: all)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="labels JSON (written atomically)")
    ap.add_argument(
        "--analyse",
        metavar="LABELS",
        help="no labelling: how well the clips' motion statistics predict the labels in LABELS "
        "(leave-one-out ridge regression; prints a table)",
    )


def register(subparsers) -> None:
    p = subparsers.add_parser("label-timing", help="per-clip timing labels of training clips (TOP's supervised term)")
    add_arguments(p)
    p.set_defaults(func=cmd)


def _ladder(text: str) -> tuple[float, ...]:
    from top_core.errors import ConfigError

    try:
        return tuple(float(x) for x in text.split(","))
    except ValueError:
        raise ConfigError(f"--ladder {text!r}: expected comma-separated numbers, e.g. 0.8,1.0,1.5,100") from None


def cmd(args) -> int:
    from top_core.errors import ConfigError
    from top_motion.bag import load_clips
    from top_policies.evaluation.runner import default_dirs
    from top_policies.model_metadata import write_json
    from top_policies.top_policy.labels import LABELS_FORMAT, LabelSearch, label_clips

    search = LabelSearch(_ladder(args.ladder), args.start)
    if args.analyse:
        return analyse(args, search)
    if not args.out:
        raise ConfigError("--out: required to write labels (or give --analyse LABELS)")
    if args.clips < 0 or args.workers < 1:
        raise ConfigError(f"--clips {args.clips} / --workers {args.workers}: expected >= 0 / >= 1")
    dirs = default_dirs()
    if args.lower != "stiff_stance":
        if not os.path.isdir(args.lower):
            raise ConfigError(f"--lower {args.lower!r}: not stiff_stance and no such policy folder")
        dirs["lower_dir"] = args.lower
    clips = []
    for path in args.dataset:
        if not os.path.exists(path):
            raise ConfigError(f"--dataset {path!r}: no such bag (generate it: top dataset generate ...)")
        if "eval" in os.path.basename(os.path.normpath(path)):
            raise ConfigError(f"--dataset {path!r}: an evaluation bag; label training clips only")
        bag = load_clips(path)
        clips += bag[: args.clips] if args.clips else bag
    t0 = time.time()

    def progress(i, n, sid, row):
        tried = " ".join(f"{v}:{'ok' if ok else 'FELL'}" for v, ok in row["trials"].items())
        print(f"[label] {i + 1}/{n} {sid}: V = {row['label']:g} ({tried})", flush=True)

    rows = label_clips(clips, search, args.lower, dirs, args.workers, progress)
    doc = {
        "format": LABELS_FORMAT,
        "command": "top label-timing "
        + " ".join(
            [f"--dataset {d}" for d in args.dataset]
            + [f"--lower {args.lower}", f"--ladder {args.ladder}", f"--start {args.start:g}", f"--clips {args.clips}"]
        ),
        "ladder": list(search.ladder),
        "lower": args.lower,
        "datasets": args.dataset,
        "wall_s": round(time.time() - t0, 1),
        "runs": sum(len(r["trials"]) for r in rows.values()),
        "clips": rows,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    write_json(args.out, doc, indent=1)
    counts = Counter(r["label"] for r in rows.values())
    print(
        f"[label] {len(rows)} clips in {doc['wall_s']:.0f} s ({doc['runs']} runs): "
        + ", ".join(f"V={v:g}: {n}" for v, n in sorted(counts.items()))
    )
    print(f"[label] wrote {args.out}")
    return 0


def analyse(args, search) -> int:
    """Print how much of each clip's label the reference's statistics explain."""
    from top_motion.bag import load_clips
    from top_policies.top_policy.labels import load_labels, predictability

    labels = load_labels(args.analyse)
    clips = [c for path in args.dataset for c in load_clips(path) if c.source_id in labels]
    if len(clips) < 3:
        from top_core.errors import ConfigError

        raise ConfigError(f"--analyse {args.analyse}: {len(clips)} of the --dataset clips are labelled, need >= 3")
    r = predictability(clips, labels, search.ladder)
    print(
        f"[label] {r['clips']} clips; label rung mean {r['label_mean_rung']:.2f}, std {r['label_std']:.2f}; "
        f"leave-one-out ridge prediction: corr {r['corr']:.2f}, rmse {r['rmse']:.2f} rungs"
    )
    print("| speed limit | clips that stand | mean rung |\n|---|---|---|")
    for row in r["predicted"]:
        print(f"| predicted rung - {row['offset']:g} | {100 * row['stands']:.1f} % | {row['mean_rung']:.2f} |")
    for i, row in enumerate(r["constant"]):
        print(f"| constant V = {row['V']:g} | {100 * row['stands']:.1f} % | {i} |")
    return 0
