"""How early the robot's own tilt announces a fall (the sixth round of docs/top_recipes.md).

    python docs/top_recipes/tilt_lead_time.py [N]

The first N clips (default 40) of T_train on the stiff stance at the speed limit 1.5 rad/s, in
the fast evaluator. For each clip: the projected-gravity tilt |g_xy| per tick. Printed: for the
clips that stand, the largest tilt over the whole clip; for the clips that fall, the tilt 1.0,
0.5 and 0.25 s before the fall. A reactive slow-down can only help where a fall is announced by
a tilt that standing clips never reach, early enough to act on.
"""

import sys

import numpy as np

from top_motion.bag import load_clips
from top_policies.evaluation.runner import ControllerSpec, Evaluator

n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
ev = Evaluator(ControllerSpec.parse("stiff_stance+speed_limit:1.5"))
stand_max, before = [], {1.0: [], 0.5: [], 0.25: []}
for clip in load_clips("cache/datasets/T_train")[:n]:
    log = ev.run_clip(clip)
    t = np.asarray(log.t)
    g = np.linalg.norm(np.asarray(log.gravity_xy), axis=1)
    if log.fell_at is None:
        stand_max.append(g.max())
        continue
    for lead, out in before.items():
        i = int(np.searchsorted(t, log.fell_at - lead))
        out.append(g[: max(i, 1)].max())
stand_max = np.array(stand_max)
print(f"{len(stand_max)} clips stand, {len(before[1.0])} fall (of the first {n} of T_train at speed_limit 1.5)")
print(
    f"standing clips, largest tilt over the clip: median {np.median(stand_max):.3f}, "
    f"90th percentile {np.percentile(stand_max, 90):.3f}, max {stand_max.max():.3f}"
)
for lead, vals in before.items():
    v = np.array(vals)
    if v.size:
        share = np.mean(v > stand_max.max())
        print(
            f"falling clips, largest tilt up to {lead:g} s before the fall: median {np.median(v):.3f}; "
            f"above every standing clip's largest tilt on {100 * share:.0f} %"
        )
