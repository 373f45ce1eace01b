"""How much of set T a stance can stand at the original speed, from the robot model alone.

For every clip of bags/eval_T: per source frame, the predicted whole-body ZMP of the reference
with the legs at the stance (top_core.centroidal, pinocchio) at playback rate r = 1 (dt 0.01);
the clip's worst frame gives the fastest constant rate r* at which its ZMP stays inside the
support polygon. A clip with r* < 1 cannot be stood at dt 0.01 by a lower body that holds the
stance: only moving the pelvis (a hip strategy) or stepping changes its ZMP.
Printed beside each clip: the stiff stance's and the committed policy's fixed:0.01 outcome
(from the report's cached jobs).

    python docs/lower_recipes/zmp_feasibility.py [--lower runs/L3_it1000 --encoder models/vae_mtr]
"""

import argparse
import math

import numpy as np

from top_bringup import jobs
from top_bringup.eval_cli import eval_bag
from top_core.centroidal import CentroidalModel
from top_core.robots import get_robot
from top_motion.bag import load_clips
from top_policies.evaluation.runner import default_dirs


def fastest_rate(model, clip) -> tuple[float, float]:
    """(r*, share of frames whose ZMP leaves the polygon at r = 1)."""
    names = list(clip.joint_names)
    order = [names.index(n) for n in model.robot.upper_joint_names]
    p, v = clip.positions[:, order], clip.velocities[:, order]
    a = np.gradient(v, clip.dt, axis=0)
    r2 = np.array([model.max_rate_squared(model.sample(p[i], v[i], a[i]), 0.0) for i in range(len(p))])
    return math.sqrt(max(float(r2.min()), 0.0)), float(np.mean(r2 < 1.0))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", nargs="*", default=["stiff_stance+fixed:0.01", "fixed:0.01"])
    args = ap.parse_args()
    model = CentroidalModel(get_robot())
    clips = load_clips(eval_bag("T"))
    ids = [c.source_id for c in clips]
    dirs = default_dirs()
    outcome = {}
    for t in args.rows:
        _, rows = jobs.read_job(jobs.job_path("docs/results", "T", jobs.cache_key("T", t, ids, dirs)))
        outcome[t] = [r["success"] for r in rows]
    print("| clip | r* | frames outside at r = 1 (%) | " + " | ".join(args.rows) + " |")
    print("|---|---|---|" + "---|" * len(args.rows))
    feasible = []
    for i, c in enumerate(clips):
        r, share = fastest_rate(model, c)
        feasible.append(r >= 1.0)
        cells = " | ".join("ok" if outcome[t][i] else "fall" for t in args.rows)
        print(f"| {c.source_id} | {r:.2f} | {100 * share:.1f} | {cells} |")
    n = len(clips)
    print(f"\nclips whose stance ZMP stays inside at dt 0.01: {sum(feasible)} of {n} ({100 * sum(feasible) / n:.1f} %)")
    for t in args.rows:
        ok = outcome[t]
        both = sum(a and b for a, b in zip(ok, feasible, strict=True))
        print(f"{t}: stands {sum(ok)} of {n}; of them inside {both}; stands outside {sum(ok) - both}")


if __name__ == "__main__":
    main()
