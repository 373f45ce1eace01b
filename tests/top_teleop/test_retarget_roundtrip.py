"""Round trip: robot joint angles -> MuJoCo forward kinematics (fixed base) -> synthetic operator
keypoints (limbs scaled, shoulders wider, Gaussian noise) -> calibration + retargeting -> joint
angles -> hand-site positions, compared with the originals.

The synthetic operator has the robot's arm directions with human proportions: shoulders 1.25x
as far from the torso centre, upper arms 1.4x, forearms 1.7x, hands 0.6x as long as the G1's.
Its shoulder keypoint is the robot's functional shoulder centre (the glenohumeral joint's
analogue, see top_teleop.retarget). The trajectory is 4 s at 100 Hz of smooth random motion of
all 15 upper joints (waist yaw up to +-0.4 rad, speeds up to ~2 rad/s), inside the limits.

Measured on the dev machine (2 cores shared with a training job; IK: mink + daqp,
top_teleop.arm_ik), hand-site position error:

    per-frame IK, exact keypoints, hand pointing          mean 2.4 mm, max 4.6 mm
    per-frame IK, 2 mm noise, hand pointing               mean 6.2 mm, max 15.3 mm
    per-frame IK, 2 mm noise, hand orientations           mean 4.4 mm, max 10.7 mm
    streamed output (default 30 ms smoothing), 2 mm noise mean 13.2 mm, max 26.8 mm
      ... against the truth 30 ms earlier (i.e. lag only)  mean 4.3 mm, max 8.3 mm
    retargeting rate (IK + filter, one thread)            520-630 Hz, the same in CPU time

The rate is printed here and measured by `make bench` (bench_retargeting), not asserted: a
test's timing measures the machine's load as much as the code.

The first second (the soft start from the rest pose) is not scored.
(The streamed error is mostly the filter's ~30 ms lag at up to ~2 rad/s; against the delayed
truth it is below the per-frame error, i.e. the smoothing removes noise.)

The exact-keypoint residual is the G1's shoulder: its three axes do not meet, so the upper-arm
length varies with the pose (5 mm std over the shoulder range, even about the fitted centre)
while the mapping assumes one length. Noise enters the
hand pointing direction through the short wrist-hand segment; orientations avoid that.
"""

import time
from typing import NamedTuple

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from top_core.model import RobotModel
from top_core.robots import get_robot
from top_motion.kinematics import UpperBodyKinematics
from top_teleop.keypoints import make_pose
from top_teleop.retarget import RetargetConfig, Retargeter

ROBOT = get_robot()
SCALE = {"shoulder": 1.25, "upper": 1.4, "fore": 1.7, "hand": 0.6}
T = 400


@pytest.fixture(scope="module")
def kin():
    return UpperBodyKinematics(ROBOT)


class FixedBaseFK:
    """Hand sites, elbows, wrist points and the torso frame, relative to the pelvis, on the
    fixed-base model (an independent model from the retargeter's)."""

    def __init__(self):
        rm = self.robot_model = RobotModel.build(ROBOT, fixed_base=True)
        self.m, self.d = rm.model, mujoco.MjData(rm.model)
        self.qadr = rm.qpos_idx[ROBOT.upper_indices]

        def body(n):
            return mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, n)

        self.elbow = [body(b) for b in ROBOT.elbow_bodies]
        # the wrist point: the body of the wrist pitch joint
        self.wrist = [
            int(self.m.jnt_bodyid[mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_JOINT, f"{s}_wrist_pitch_joint")])
            for s in ("left", "right")
        ]

    def __call__(self, q):
        m, d, rm = self.m, self.d, self.robot_model
        d.qpos[:] = m.qpos0
        d.qpos[rm.qpos_idx] = ROBOT.default_positions
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(m, d)
        p0 = d.xpos[rm.base_body].copy()
        return {
            "elbow": d.xpos[self.elbow] - p0,
            "wrist": d.xpos[self.wrist] - p0,
            "hand": d.site_xpos[rm.hand_sites] - p0,
            "hand_rotation": d.site_xmat[rm.hand_sites].reshape(2, 3, 3).copy(),
            "torso": d.xpos[rm.torso_body] - p0,
            "torso_rotation": d.xmat[rm.torso_body].reshape(3, 3).copy(),
        }


@pytest.fixture(scope="module")
def fk():
    return FixedBaseFK()


def trajectory(seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    up = ROBOT.upper_indices
    lo, hi = ROBOT.lower_limits[up] + 0.15, ROBOT.upper_limits[up] - 0.15
    rest = ROBOT.default_positions[up]
    t = np.arange(T)[:, None] * 0.01
    amp = np.array([0.4] + [0.6, 0.4, 0.5, 0.5, 0.5, 0.4, 0.4] * 2)
    offset = np.array([0, -0.5, 0.3, 0, -0.3, 0, 0, 0, -0.5, -0.3, 0, -0.3, 0, 0, 0])
    freq, phase = rng.uniform(0.1, 0.5, 15), rng.uniform(0, 2 * np.pi, 15)
    return np.clip(rest + offset + amp * np.sin(2 * np.pi * freq * t + phase), lo, hi)


class SyntheticOperator:
    def __init__(self, fk, shoulder_t, noise, orientations, seed=1):
        self.fk, self.shoulder_t, self.noise, self.orientations = fk, shoulder_t, noise, orientations
        self.rng = np.random.default_rng(seed)
        # the operator's trackers sit at an arbitrary rotation to the robot's hand frame
        self.mount = [Rotation.random(random_state=seed + k).as_matrix() for k in range(2)]

    def __call__(self, q):
        p = self.fk(q)
        c, rt = p["torso"], p["torso_rotation"]
        names, pts, oris = ["pelvis"], [np.zeros(3)], [np.zeros(4)]
        for i, side in enumerate(("left", "right")):
            s_robot = c + rt @ self.shoulder_t[i]
            s = c + SCALE["shoulder"] * (s_robot - c)
            e = s + SCALE["upper"] * (p["elbow"][i] - s_robot)
            w = e + SCALE["fore"] * (p["wrist"][i] - p["elbow"][i])
            h = w + SCALE["hand"] * (p["hand"][i] - p["wrist"][i])
            for part, x in (("shoulder", s), ("elbow", e), ("wrist", w), ("hand", h)):
                names.append(f"{side}_{part}")
                pts.append(x + self.rng.normal(0.0, self.noise, 3))
                oris.append(np.zeros(4))
            if self.orientations:
                r = Rotation.from_matrix(p["hand_rotation"][i] @ self.mount[i])
                r = Rotation.from_rotvec(self.rng.normal(0.0, 0.01, 3)) * r if self.noise else r
                oris[-1] = r.as_quat()  # x y z w, on the hand keypoint
        return make_pose(names, np.array(pts), np.array(oris) if self.orientations else None)


def run(kin, fk, *, noise, orientations, config=None):
    rt = Retargeter(config=config or RetargetConfig(), kinematics=kin)
    op = SyntheticOperator(fk, rt.shoulder_t, noise, orientations)
    rest = ROBOT.default_positions[ROBOT.upper_indices]
    rt.calibrate([op(rest) for _ in range(20)])
    q_true = trajectory()
    poses = [op(q) for q in q_true]
    results, elapsed, cpu = [], 0.0, 0.0
    for pose in poses:
        t0, c0 = time.perf_counter(), time.thread_time()
        results.append(rt.step(pose, 0.01))
        elapsed += time.perf_counter() - t0
        cpu += time.thread_time() - c0
    skip = 100  # the first second ramps from the rest pose (start_ramp_time)
    truth = np.array([fk(q)["hand"] for q in q_true[skip:]])
    ik = np.array([fk(r.ik.q)["hand"] for r in results[skip:]])
    out = np.array([fk(r.q)["hand"] for r in results[skip:]])
    err_ik = np.linalg.norm(ik - truth, axis=2) * 1e3
    err_out = np.linalg.norm(out - truth, axis=2) * 1e3
    # the filter's output is the truth delayed by about its time constant: the error against the
    # delayed truth separates smoothing (noise removed) from lag
    all_truth = np.array([fk(q)["hand"] for q in q_true])
    lagged = {k: np.linalg.norm(out - all_truth[skip - k : T - k], axis=2) * 1e3 for k in range(6)}
    return rt, results, err_ik, err_out, Rate(len(poses) / elapsed, len(poses) / cpu), lagged


class Rate(NamedTuple):
    wall: float  # frames per second of wall-clock time
    cpu: float  # frames per second of this thread's CPU time


def report(label, err, rate=None):
    print(
        f"\n{label}: hand error mean {err.mean():.1f} mm, max {err.max():.1f} mm"
        + (f", {rate.wall:.0f} Hz ({rate.cpu:.0f} Hz of CPU time)" if rate else "")
    )


def test_exact_keypoints_retarget_to_millimetres(kin, fk):
    rt, results, err_ik, err_out, rate, _ = run(kin, fk, noise=0.0, orientations=False)
    report("exact keypoints, pointing", err_ik, rate)
    assert err_ik.mean() < 5.0 and err_ik.max() < 12.0


def test_noisy_keypoints_with_and_without_orientations(kin, fk):
    _, _, err_point, err_stream, rate, lagged = run(kin, fk, noise=0.002, orientations=False)
    report("2 mm noise, pointing", err_point, rate)
    report("2 mm noise, pointing, streamed (default filter)", err_stream)
    delay = min(lagged, key=lambda k: lagged[k].mean())
    report(f"2 mm noise, pointing, streamed vs the truth {delay * 10} ms earlier", lagged[delay])
    assert 1 <= delay <= 4 and lagged[delay].mean() < err_point.mean()  # smoothing removes noise
    rt, results, err_ori, _, rate, _ = run(kin, fk, noise=0.002, orientations=True)
    report("2 mm noise, orientations", err_ori, rate)
    assert err_point.mean() < 10.0 and err_point.max() < 30.0
    assert err_ori.mean() < 7.0 and err_ori.max() < 20.0
    assert err_stream.mean() < 20.0 and err_stream.max() < 50.0
    assert all(cal is not None for cal in rt.calibration.hand_offsets)


def test_output_respects_joint_position_and_velocity_limits(kin, fk):
    rt, results, *_ = run(kin, fk, noise=0.002, orientations=False)
    q = np.array([r.q for r in results])
    dq = np.array([r.dq for r in results])
    assert np.all((rt.lower - 1e-12 <= q) & (q <= rt.upper + 1e-12))
    vmax = rt.kin.velocity_limits * rt.config.velocity_scale
    assert np.all(np.abs(np.diff(q, axis=0)) <= vmax * 0.01 + 1e-9)
    assert np.all(np.abs(dq) <= vmax + 1e-9) and np.all(np.isfinite(dq))
    # velocity = smoothed finite difference: it agrees with the positions on average
    fd = np.diff(q, axis=0) / 0.01
    assert np.abs(dq[1:].mean(axis=0) - fd.mean(axis=0)).max() < 0.05
