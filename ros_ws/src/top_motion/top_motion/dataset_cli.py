"""``top dataset``: generate motion bags and inspect them.

    top dataset generate --set M --split train --clips 400 --seed 0          # -> cache/datasets/M_train_s0_n400
    top dataset generate --set T --split test --clips 50 --out bags/eval_T --min-minutes 10
    top dataset info bags/eval_M

Wire it into a CLI with ``register(subparsers)``; each sub-command returns an exit code.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from top_core.errors import ConfigError, UnknownNameError
from top_motion.bag import BagSummary, bag_info, write_clips
from top_motion.clip import DT, Clip
from top_motion.generator import GENERATOR_VERSION, SPLITS, GeneratorConfig, MotionGenerator

DATASET_SETS = ("M", "T", "R", "demo")
DEFAULT_CACHE = Path("cache") / "datasets"
# The demo: long clips of the showiest T categories.
DEMO_CATEGORIES = ("dance", "overhead")
DEMO_CONFIG = GeneratorConfig(min_duration=13.0)


def default_out_dir(set_name: str, split: str, seed: int, n_clips: int) -> Path:
    root = Path(os.environ.get("TOP_ROOT", "."))
    return root / DEFAULT_CACHE / f"{set_name}_{split}_s{seed}_n{n_clips}"


def generate(
    set_name: str,
    out_dir: str | Path,
    n_clips: int,
    seed: int,
    split: str,
    *,
    min_frames: int = 0,
    overwrite: bool = False,
    categories: Sequence[str] | None = None,
    config: GeneratorConfig | None = None,
    progress: Callable[[int, Clip], None] | None = None,
) -> BagSummary:
    """Generate ``n_clips`` clips of set M, T or demo (T, long showy clips) into a bag at ``out_dir``.

    Clip i of (set, split, seed) is always the same clip; ``min_frames`` keeps adding clips
    until the bag holds at least that many frames. Returns the bag's summary.
    """
    if set_name not in DATASET_SETS:
        raise UnknownNameError("dataset set", set_name, DATASET_SETS)
    if split not in SPLITS:
        raise UnknownNameError("split", split, SPLITS)
    if not (1 <= n_clips <= 100000):
        raise ConfigError(f"n_clips={n_clips}: valid range [1, 100000]")
    if not (0 <= seed < 2**32):
        raise ConfigError(f"seed={seed}: valid range [0, 2^32)")
    gen_set = "T" if set_name == "demo" else set_name
    if set_name == "demo":
        categories = categories or DEMO_CATEGORIES
        config = config or DEMO_CONFIG
    gen = MotionGenerator(gen_set, config)
    if categories:
        for c in categories:
            if c not in gen.categories:
                raise UnknownNameError(f"category of set {gen_set}", c, gen.categories)

    def stream() -> Iterator[Clip]:
        frames = 0
        i = 0
        while i < n_clips or frames < min_frames:
            cat = categories[i % len(categories)] if categories else None
            clip = gen.clip(i, seed, split, category=cat)
            frames += clip.frames
            if progress is not None:
                progress(i, clip)
            yield clip
            i += 1

    dataset = {
        "set": set_name,
        "generator_set": gen_set,
        "split": split,
        "seed": seed,
        "generator_version": GENERATOR_VERSION,
        "robot": gen.kin.robot.name,
        "config": {k: getattr(gen.config, k) for k in gen.config.__dataclass_fields__},
    }
    return write_clips(out_dir, stream(), dataset=dataset, overwrite=overwrite)


# ---------------------------------------------------------------- command line
def cmd_generate(args) -> int:
    out = Path(args.out) if args.out else default_out_dir(args.set, args.split, args.seed, args.clips)
    t0 = time.monotonic()

    def progress(i: int, clip: Clip) -> None:
        if args.verbose or (i + 1) % 25 == 0:
            print(
                f"  clip {i + 1}: {clip.source_id} {clip.frames} frames, peak {clip.metadata['peak_joint_speed']} "
                f"rad/s ({time.monotonic() - t0:.1f} s)",
                file=sys.stderr,
                flush=True,
            )

    summary = generate(
        args.set,
        out,
        args.clips,
        args.seed,
        args.split,
        min_frames=int(args.min_minutes * 60 / DT),
        overwrite=args.force,
        progress=progress,
    )
    wall = time.monotonic() - t0
    print(
        f"wrote {summary.path}: {summary.clips} clips, {summary.frames} frames "
        f"({summary.frames * DT / 60:.1f} min), {summary.size_bytes / 1e6:.2f} MB in {wall:.1f} s"
    )
    return 0


def format_info(info: dict) -> str:
    ds = info.get("dataset") or {}
    lines = [
        f"bag:        {info['path']}",
        f"set/split:  {ds.get('set', '?')}/{ds.get('split', '?')} (seed {ds.get('seed', '?')}, "
        f"generator v{ds.get('generator_version', '?')})",
        f"clips:      {info['clips']}",
        f"frames:     {info['frames']} ({info['minutes']} min at {1 / DT:.0f} Hz)",
        f"categories: {', '.join(f'{k} {v}' for k, v in sorted(info['categories'].items()))}",
        f"peak speed: {info['peak_joint_speed_max']} rad/s (fastest clip)",
        f"size:       {info['size_bytes'] / 1e6:.2f} MB",
    ]
    return "\n".join(lines)


def cmd_info(args) -> int:
    info = bag_info(args.bag, args.topic)
    print(json.dumps(info, indent=2, sort_keys=True) if args.json else format_info(info))
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``dataset generate`` and ``dataset info`` to an argparse subparsers object.

    Each leaf parser sets ``func`` (args -> exit code), as the ``top`` CLI expects.
    """
    p = subparsers.add_parser("dataset", help="generate and inspect upper-body motion bags")
    sub = p.add_subparsers(dest="dataset_command", required=True)

    g = sub.add_parser("generate", help="generate a motion set into a rosbag2 (MCAP) bag")
    g.add_argument(
        "--set",
        required=True,
        choices=DATASET_SETS,
        help="M: manipulation; T: unseen, harder; R: random poses (training only); demo",
    )
    g.add_argument(
        "--out", default="", help=f"bag folder to create (default: {DEFAULT_CACHE}/<set>_<split>_s<seed>_n<N>)"
    )
    g.add_argument("--clips", type=int, default=50, help="number of clips (default 50)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--split", default="train", choices=SPLITS, help="which split's stream of clips")
    g.add_argument("--min-minutes", type=float, default=0.0, help="add clips until the bag holds this much motion")
    g.add_argument("--force", action="store_true", help="replace an existing bag")
    g.add_argument("--verbose", action="store_true", help="one line per clip")
    g.set_defaults(func=cmd_generate)

    i = sub.add_parser("info", help="summary of a motion bag")
    i.add_argument("bag")
    i.add_argument("--topic", default="/reference/motion")
    i.add_argument("--json", action="store_true", help="machine-readable output")
    i.set_defaults(func=cmd_info)
    return p


def main(argv=None) -> int:
    """``python -m top_motion.dataset_cli ...`` (the same commands without the ``top`` wrapper)."""
    from top_core.errors import TopError

    parser = argparse.ArgumentParser(prog="top")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TopError as e:
        print(f"top: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
