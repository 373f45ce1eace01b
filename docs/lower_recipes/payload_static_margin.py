"""How close a payload at the hands brings set M's static centre of mass to the edge of the feet.

For the first clips of bags/eval_M and each payload per hand: the whole-body CoM of every fifth
reference frame with the legs at the stance (top_core.centroidal, pinocchio, the payload a point
mass at each palm as the simulator has it), as a signed distance to the support polygon
(positive inside). No speed enters: a clip whose static margin is near zero cannot be held by a
lower body that keeps the stance, at any playback speed; only moving the pelvis back changes it.
Printed beside each clip: the default controller's outcome with 3 kg a hand, from the report's
cached payload jobs (when they are there).

    python docs/lower_recipes/payload_static_margin.py [--clips 16] [--payloads 0 1 3]
"""

import argparse

import numpy as np

from top_bringup import jobs
from top_bringup.controllers import DEFAULT_CONTROLLER
from top_bringup.eval_cli import eval_bag
from top_core.centroidal import CentroidalModel
from top_core.robots import get_robot
from top_motion.bag import load_clips
from top_policies.evaluation.runner import default_dirs


def static_margin(model: CentroidalModel, clip, stride: int = 5) -> float:
    """The smallest signed distance (m) of the static CoM to the support polygon over the clip."""
    names = list(clip.joint_names)
    order = [names.index(n) for n in model.robot.upper_joint_names]
    p = clip.positions[:, order]
    return min(model.margin(model.com(p[i])[:2]) for i in range(0, len(p), stride))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", type=int, default=16)
    ap.add_argument("--payloads", type=float, nargs="*", default=[0.0, 1.0, 3.0])
    args = ap.parse_args()
    robot = get_robot()
    clips = load_clips(eval_bag("M"))[: args.clips]
    ids = [c.source_id for c in clips]
    key = jobs.cache_key("M", DEFAULT_CONTROLLER, ids, default_dirs(), 3.0)
    cache = jobs.job_path("docs/results", "M_payload3", key)
    try:
        _, rows = jobs.read_job(cache)
        outcome = ["ok" if r["success"] else "fall" for r in rows]
    except FileNotFoundError:
        outcome = ["-"] * len(clips)
    margins = {kg: [static_margin(CentroidalModel(robot, payload_kg=kg), c) for c in clips] for kg in args.payloads}
    heads = [f"margin {kg:g} kg (cm)" for kg in args.payloads] + [f"{DEFAULT_CONTROLLER}, 3 kg"]
    print("| clip | " + " | ".join(heads) + " |")
    print("|---|" + "---|" * (len(args.payloads) + 1))
    for i, c in enumerate(clips):
        cells = " | ".join(f"{100 * margins[kg][i]:.1f}" for kg in args.payloads)
        print(f"| {c.source_id} | {cells} | {outcome[i]} |")
    for kg in args.payloads:
        m = np.array(margins[kg])
        low = int(np.sum(m < 0.02))
        print(f"\n{kg:g} kg a hand: median static margin {100 * np.median(m):.1f} cm; under 2 cm on {low} clips")


if __name__ == "__main__":
    main()
