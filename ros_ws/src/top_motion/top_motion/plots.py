"""Figures and tables of the motion sets (matplotlib, no ROS).

    python -m top_motion.plots            # docs/figures/dataset_M_vs_T.png and bags/README.md

``plot_m_vs_t`` draws joint-speed and amplitude distributions of set M against set T;
``bags_table`` is the markdown table of the committed bags.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from top_motion.bag import MotionBag, bag_info, load_clips
from top_motion.clip import DT, Clip

COLORS = {"M": "#1f77b4", "T": "#d62728"}


def _root() -> Path:
    return Path(os.environ.get("TOP_ROOT", "."))


def plot_m_vs_t(m_bag: str | Path, t_bag: str | Path, out: str | Path) -> Path:
    """Write a 2x2 figure: per-clip peak joint speed, per-frame fastest-joint speed, per-clip
    amplitude (largest range of one joint) and per-clip peak hand speed, M against T."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sets: dict[str, list[Clip]] = {"M": load_clips(m_bag), "T": load_clips(t_bag)}
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))

    def meta(name: str, key: str) -> np.ndarray:
        return np.array([c.metadata[key] for c in sets[name]], dtype=float)

    panels = [
        (axes[0, 0], "peak_joint_speed", "peak joint speed per clip (rad/s)", "clips"),
        (axes[1, 0], "amplitude", "amplitude per clip: largest joint range (rad)", "clips"),
        (axes[1, 1], "peak_hand_speed", "peak hand speed per clip (m/s)", "clips"),
    ]
    for ax, key, xlabel, ylabel in panels:
        values = {s: meta(s, key) for s in sets}
        bins = np.linspace(0.0, max(v.max() for v in values.values()) * 1.05, 30)
        for s, v in values.items():
            ax.hist(v, bins=bins, alpha=0.6, color=COLORS[s], label=f"{s} (median {np.median(v):.2f})")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.legend()
    ax = axes[0, 1]
    speeds = {s: np.concatenate([np.abs(c.velocities).max(axis=1) for c in clips]) for s, clips in sets.items()}
    bins = np.linspace(0.0, max(v.max() for v in speeds.values()) * 1.05, 60)
    for s, v in speeds.items():
        moving = v[v > 1e-3]
        ax.hist(
            moving,
            bins=bins,
            alpha=0.6,
            color=COLORS[s],
            density=True,
            label=f"{s} (p95 {np.percentile(moving, 95):.2f})",
        )
    ax.set_yscale("log")
    ax.set_xlabel("fastest joint speed per frame, moving frames (rad/s)")
    ax.set_ylabel("density")
    ax.legend()
    minutes = {s: sum(c.frames for c in clips) * DT / 60 for s, clips in sets.items()}
    fig.suptitle(
        f"Set M (manipulation, {len(sets['M'])} clips, {minutes['M']:.1f} min) vs set T "
        f"(unseen, harder, {len(sets['T'])} clips, {minutes['T']:.1f} min)"
    )
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def bags_table(bags: Sequence[str | Path]) -> str:
    """Markdown table of motion bags: clips, frames, minutes, categories, speeds, size."""
    rows = [
        "| bag | set / split | clips | frames | minutes | categories | peak joint speed, median / max (rad/s) | size |",
        "|---|---|---:|---:|---:|---|---|---:|",
    ]
    total = 0
    for b in bags:
        info = bag_info(b)
        ds = info["dataset"] or {}
        with MotionBag(b) as bag:  # clip_info only: no frame decoding
            peaks = np.array([i["peak_joint_speed"] for i in bag.clip_infos()])
        cats = ", ".join(f"{k} {v}" for k, v in sorted(info["categories"].items()))
        total += info["size_bytes"]
        rows.append(
            f"| `{Path(b).name}` | {ds.get('set', '?')} / {ds.get('split', '?')} (seed {ds.get('seed', '?')}) "
            f"| {info['clips']} | {info['frames']} | {info['frames'] * DT / 60:.1f} | {cats} "
            f"| {np.median(peaks):.2f} / {peaks.max():.2f} | {info['size_bytes'] / 1e6:.2f} MB |"
        )
    rows.append(f"| **total** | | | | | | | **{total / 1e6:.2f} MB** |")
    return "\n".join(rows)


README_HEAD = """# Motion bags

rosbag2 bags (MCAP storage, zstd chunk compression) of upper-body motion for the 15 upper
joints of the G1 at 100 Hz, written by `top dataset generate` (see `top_motion.generator`).
Topics: `/reference/motion` (`top_msgs/msg/MotionFrame`, every frame, clips back to back) and
`/reference/clip_info` (`std_msgs/msg/String`, one JSON object per clip: category, duration,
peak joint speed, amplitude, crc32). Load with `top_motion.bag.load_clips(path)`, inspect with
`top dataset info BAG`, play with `bag_player --ros-args -p bag:=bags/eval_M` (add
`-p use_sim_time:=true` in a sim graph), record with `bag_recorder --ros-args -p topics:=[/reference/motion]`.

- `eval_M`: set M (manipulation-like, moderate speed: reach, grasp-and-place, hand-over, wipe,
  pour), test split.
- `eval_T`: set T (unseen, harder: arms overhead, conducting, dance, asymmetric swings, sudden
  stops), test split. Not a time-scaled M: other generators, other categories.
- `demo_T`: two long clips of T for the demo.

Training sets are not committed: `top dataset generate --set M --split train --clips 400`
regenerates them into `cache/datasets/` (deterministic in set, split, seed and clip index).

"""

REGENERATE = """
Regenerate (byte-identical; `python -m top_motion.dataset_cli dataset ...` runs the same commands):

```
top dataset generate --set M --split test --seed 0 --clips 45 --min-minutes 10 --out bags/eval_M --force
top dataset generate --set T --split test --seed 0 --clips 50 --min-minutes 10 --out bags/eval_T --force
top dataset generate --set demo --split test --seed 0 --clips 2 --out bags/demo_T --force
python -m top_motion.plots
```
"""


def write_bags_readme(bags: Sequence[str | Path], out: str | Path) -> Path:
    out = Path(out)
    out.write_text(README_HEAD + bags_table(bags) + "\n" + REGENERATE)
    return out


def main(argv=None) -> int:
    root = _root()
    bags = [root / "bags" / n for n in ("eval_M", "eval_T", "demo_T")]
    fig = plot_m_vs_t(bags[0], bags[1], root / "docs" / "figures" / "dataset_M_vs_T.png")
    readme = write_bags_readme(bags, root / "bags" / "README.md")
    print(f"wrote {fig} and {readme}")
    print(bags_table(bags))
    return 0


if __name__ == "__main__":
    sys.exit(main())
