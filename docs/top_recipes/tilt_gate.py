"""A tilt-gated speed limit on the stiff stance (the sixth round of docs/top_recipes.md): the
speed limit V_FAST, dropped to V_SLOW for HOLD s whenever the robot's tilt |g_xy| exceeds THR.

    python docs/top_recipes/tilt_gate.py V_FAST V_SLOW THR HOLD N [BAG]

The first N clips of BAG (default cache/datasets/T_train) in the fast evaluator. A measurement of
what reacting to the robot's state buys over the reference alone, not a controller of the stack.
"""

import sys

import numpy as np

from top_core.retiming.retimers import SpeedLimit
from top_core.robots import get_robot
from top_motion.bag import load_clips
from top_policies.evaluation.metrics import episode_metrics
from top_policies.evaluation.runner import ControllerSpec, Evaluator
from top_policies.lower_body.observation import projected_gravity_batch

robot = get_robot()
vf, vs, thr, hold = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
n = int(sys.argv[5])
bag = sys.argv[6] if len(sys.argv) > 6 else "cache/datasets/T_train"
ev = Evaluator(ControllerSpec.parse(f"stiff_stance+speed_limit:{vf:g}"))
fast = ev.dt_source
slow = SpeedLimit(vs, 10, 0.02, 0.3).predict
state = {"until": -1.0}


def gated(context):
    st = context["state"]
    t = context["sim"].time
    g = projected_gravity_batch(np.asarray(st.base_quat, dtype=np.float64)[None])[0]
    if np.linalg.norm(g[:2]) > thr:
        state["until"] = t + hold
    return slow(context) if t < state["until"] else fast(context)


ev.dt_source = gated
ok, tc = [], []
for clip in load_clips(bag)[:n]:
    state["until"] = -1.0
    m = episode_metrics(ev.run_clip(clip), robot.upper_indices, robot.leg_indices)
    ok.append(m.success)
    tc.append(m.time_cost)
print(
    f"gate V {vf}->{vs} at tilt {thr} hold {hold}s: {100 * np.mean(ok):.1f} % in {np.mean(tc):.1f} s "
    f"({n} clips of {bag})"
)
