"""TeleopSession (pure): calibration, the fixed-rate frame schedule, stale holds, failures."""

import numpy as np
import pytest

from top_motion.kinematics import UpperBodyKinematics
from top_teleop.keyboard import KeyboardJog
from top_teleop.keypoints import make_pose
from top_teleop.recording import FilePlayer
from top_teleop.retarget import Retargeter
from top_teleop.sample_motion import fast_wave
from top_teleop.session import TeleopSession
from top_teleop.skeleton import OperatorSkeleton
from top_teleop.sources import LatestPose

P = 0.01


@pytest.fixture(scope="module")
def kin():
    return UpperBodyKinematics()


def test_keyboard_session_streams_contiguous_frames_and_catches_up_late_ticks(kin):
    jog = KeyboardJog()
    s = TeleopSession(jog, Retargeter(kinematics=kin), period=P, max_burst=5)
    assert s.calibrated  # the keyboard brings its own neutral pose
    frames = []
    for now in (100.0, 100.01, 100.02, 100.05):  # the last tick is 2 frames late
        frames += s.tick(now).frames
    assert [f.index for f in frames] == [0, 1, 2, 3, 4, 5]
    assert [f.source_time for f in frames] == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
    frames = s.tick(100.5).frames  # far behind: burst capped, clock skips
    assert len(frames) == 5 and frames[0].index == 6 and s.overruns == 45 - 5
    jog.handle("w")
    out = s.tick(100.52)
    assert len(out.frames) == 2 and len(out.poses) == 1
    assert "Hz" in s.status(100.52) and "stale: no" in s.status(100.52)


def test_live_session_calibrates_from_fresh_poses_then_holds_when_stale(kin):
    src = LatestPose(stale_timeout=0.1)
    s = TeleopSession(src, Retargeter(kinematics=kin), period=P, calibration_frames=3)
    neutral = OperatorSkeleton().neutral()
    assert s.tick(0.0).frames == [] and "calibrating (0/3" in s.status(0.0)
    for k in range(3):
        src.update(neutral.with_time(k * 0.01), k * 0.01)
        out = s.tick(k * 0.01)
    assert s.calibrated and len(out.frames) == 1 and out.frames[0].index == 0
    frames = []
    for k in range(3, 30):
        frames += s.tick(k * 0.01).frames
    # no new pose for > 0.1 s: stale from t = 0.13, and a silent operator gets no frames (the
    # time optimizer holds on the last one) while the session clock stops
    assert [f.index for f in frames] == list(range(1, 11)) and not any(f.stale for f in frames)
    assert "stale: yes" in s.status(0.3)
    assert s.tick(5.0).frames == []
    src.update(neutral.with_time(5.0), 5.0)  # the operator is back after 4.9 s of silence
    out = s.tick(5.0)
    assert [f.index for f in out.frames] == [11] and out.frames[0].source_time == pytest.approx(11 * P)
    assert [f.index for f in s.tick(5.02).frames] == [12, 13]  # on the frame clock again, no burst


def test_a_restarted_sender_closes_the_clip_and_starts_the_next(kin):
    src = LatestPose(stale_timeout=1.0)
    s = TeleopSession(src, Retargeter(kinematics=kin), period=P, calibration_frames=1, recalibrate_on_restart=True)
    neutral = OperatorSkeleton().neutral()
    src.update(neutral.with_time(0.0), 0.0)
    frames = s.tick(0.0).frames + s.tick(0.05).frames
    assert [f.index for f in frames] == list(range(6)) and {f.clip for f in frames} == {0}
    src.update(neutral.with_time(0.0), 0.06, stream=1)  # the sender's clock is at 0 again
    out = s.tick(0.06).frames
    close = out[0]
    assert (close.clip, close.index, close.last) == (0, 6, True) and not close.velocity.any()
    assert s.clip == 1 and s.calibrations == 2  # recalibrated from the new stream's first pose
    rest = out[1:] + s.tick(0.08).frames
    assert rest and rest[0].index == 0 and {f.clip for f in rest} == {1}
    assert [f.index for f in rest] == list(range(len(rest)))


def test_a_degenerate_pose_repeats_the_last_output_and_is_counted(kin):
    src = LatestPose(stale_timeout=1.0)
    neutral = OperatorSkeleton().neutral()
    s = TeleopSession(src, Retargeter(kinematics=kin), period=P, calibration_frames=1)
    src.update(neutral, 0.0)
    good = s.tick(0.0).frames[0]
    pos = neutral.positions.copy()
    pos[neutral.names.index("left_shoulder")] = pos[neutral.names.index("right_shoulder")]  # no shoulder line
    src.update(make_pose(neutral.names, pos), 0.01)
    out = s.tick(0.01)
    assert out.frames[0].index == 1 and np.isnan(out.frames[0].ik_error)
    np.testing.assert_allclose(out.frames[0].position, good.position)
    assert not out.frames[0].velocity.any() and s.failures["retarget"] == 1
    assert out.errors and "shoulder" in out.errors[0][1]


def test_bad_calibration_pose_is_reported_and_retried(kin):
    src = LatestPose()
    neutral = OperatorSkeleton().neutral()
    s = TeleopSession(src, Retargeter(kinematics=kin), period=P, calibration_frames=1)
    src.update(make_pose(neutral.names, neutral.positions * 0.1), 0.0)  # centimetres sent as metres
    out = s.tick(0.0)
    assert not s.calibrated and out.errors[0][0] == "calibration" and "outside" in s.status(0.0)
    src.update(neutral, 0.01)
    s.tick(0.01)
    assert s.calibrated


def test_file_session_samples_each_frame_and_flags_the_last(kin):
    rec = fast_wave(duration=0.5)
    s = TeleopSession(FilePlayer(rec), Retargeter(kinematics=kin), period=P, sampled=True, max_burst=100)
    assert s.calibrated
    out = s.tick(0.0)
    frames = out.frames + s.tick(0.6).frames
    assert [f.index for f in frames] == list(range(51)) and frames[-1].last and s.ended
    assert not any(f.last for f in frames[:-1]) and len(out.poses) == 1
    assert s.tick(1.0).frames == [] and "end_of_file" in s.status(1.0)


def test_calibration_refuses_a_raised_or_moving_arm_and_names_the_side(kin):
    from top_core.errors import InvalidInputError

    neutral = OperatorSkeleton().neutral()
    names = list(neutral.names)
    rt = Retargeter(kinematics=kin)

    def moved(pose, name, delta):
        pos = pose.positions.copy()
        pos[names.index(name)] += delta
        return make_pose(names, pos)

    # the left forearm raised forward (wrist 0.2 m ahead of and up to the elbow): not hanging
    elbow = neutral.position("left_elbow")
    raised = moved(neutral, "left_wrist", (elbow + [0.2, 0.0, 0.05]) - neutral.position("left_wrist"))
    with pytest.raises(InvalidInputError, match="the left forearm is .* deg from hanging straight down"):
        rt.calibrate([raised] * 3)
    # the right wrist swinging 0.15 m between calibration poses: not still
    swing = [neutral, moved(neutral, "right_wrist", [0.15, 0.0, 0.0]), neutral]
    with pytest.raises(InvalidInputError, match="the right wrist moved 0.1.. m during calibration"):
        rt.calibrate(swing)
    assert not rt.calibrated
    rt.calibrate([neutral] * 3)  # the neutral pose itself is accepted
    assert rt.calibrated


def _starting_raised(rec, raised_for: float):
    """``rec`` with ``raised_for`` s of the left forearm raised forward put before it."""
    from top_teleop.recording import PoseRecording

    names = list(rec.names)
    k = int(round(raised_for / P))
    lead = np.repeat(rec.positions[:1], k, axis=0)
    elbow, wrist = names.index("left_elbow"), names.index("left_wrist")
    lead[:, wrist] = lead[:, elbow] + [0.2, 0.0, 0.05]
    times = np.concatenate([np.arange(k) * P, rec.times - rec.times[0] + k * P])
    return PoseRecording.create(times, names, np.concatenate([lead, rec.positions]), source="raised_start")


def test_a_recording_that_starts_in_motion_calibrates_from_its_first_neutral_stretch(kin):
    rec = _starting_raised(fast_wave(duration=1.0), 0.25)
    s = TeleopSession(FilePlayer(rec), Retargeter(kinematics=kin), period=P, sampled=True, max_burst=200)
    assert s.calibrated
    # the first neutral window of 10 poses starts at 0.30 s (0.25 s raised; windows of 0.10 s)
    assert "from the recording's poses at 0.30-0.40 s: its start is not neutral" in s.calibration_note
    assert "left forearm" in s.calibration_note
    frames = s.tick(0.0).frames + s.tick(2.0).frames
    assert frames[0].index == 0 and frames[-1].last  # the whole recording is played, its start included


def test_a_recording_with_no_neutral_stretch_is_refused_by_name(kin):
    rec = _starting_raised(fast_wave(duration=0.05), 0.5)  # raised, then 0.05 s: too short a window
    s = TeleopSession(FilePlayer(rec), Retargeter(kinematics=kin), period=P, sampled=True)
    assert not s.calibrated
    assert "the left forearm is" in s.calibration_note
    assert "no later stretch of 0.10 s is neutral either" in s.calibration_note
