"""Recorded operator motion: CSV and NPZ layouts, interpolation, playback, errors naming the file,
and the sample recording bags/teleop/fast_wave.npz."""

import os

import numpy as np
import pytest

from top_teleop.recording import FilePlayer, PoseRecording, RecordingError
from top_teleop.sample_motion import fast_wave
from top_teleop.skeleton import OperatorSkeleton

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE = os.path.join(ROOT, "bags", "teleop", "fast_wave.npz")


def small_recording(n=11, with_ori=False) -> PoseRecording:
    base = OperatorSkeleton().neutral()
    t = np.arange(n) * 0.1
    pos = np.repeat(base.positions[None], n, axis=0).copy()
    w = base.names.index("left_wrist")
    pos[:, w, 0] += np.linspace(0.0, 0.1, n)  # the left wrist moves 10 cm forward in 1 s
    ori = None
    if with_ori:
        ori = np.zeros((n, len(base.names), 4))
        ori[:, base.names.index("left_hand")] = [0, 0, 0, 1]
    return PoseRecording.create(t, base.names, pos, ori)


@pytest.mark.parametrize("ext", [".csv", ".npz"])
@pytest.mark.parametrize("with_ori", [False, True])
def test_round_trip_through_both_layouts(tmp_path, ext, with_ori):
    rec = small_recording(with_ori=with_ori)
    path = str(tmp_path / f"rec{ext}")
    (rec.save_csv if ext == ".csv" else rec.save_npz)(path)
    back = PoseRecording.load(path)
    assert back.names == rec.names and back.source == path
    np.testing.assert_allclose(back.times, rec.times, atol=1e-6)
    np.testing.assert_allclose(back.positions, rec.positions, atol=1e-6)
    assert (back.orientations is None) == (not with_ori)
    if with_ori:
        assert back.pose_at(0.3).orientation("left_hand").tolist() == pytest.approx([0, 0, 0, 1])
        assert back.pose_at(0.3).orientation("right_hand") is None


def test_csv_accepts_aliases_and_comments(tmp_path):
    rec = small_recording(n=3)
    path = tmp_path / "alias.csv"
    rec.save_csv(str(path))
    lines = path.read_text().splitlines()
    header = lines[0].replace("left_", "L_").replace("right_", "R_")
    path.write_text("\n".join(["# recorded by a test", header] + lines[1:]) + "\n")
    assert PoseRecording.load(str(path)).names == rec.names


def test_interpolation_and_playback_clock():
    rec = small_recording()
    w = rec.names.index("left_wrist")
    x0 = rec.positions[0, w, 0]
    assert rec.pose_at(0.55).positions[w, 0] == pytest.approx(x0 + 0.055)
    assert rec.pose_at(-1.0).positions[w, 0] == pytest.approx(x0)  # held before the start
    player = FilePlayer(rec, rate=2.0)
    assert not player.poll(10.0).finished  # first poll starts it
    s = player.poll(10.25)
    assert s.pose.positions[w, 0] == pytest.approx(x0 + 0.05) and not s.stale
    end = player.poll(11.0)
    assert end.finished and end.pose.positions[w, 0] == pytest.approx(x0 + 0.1)
    looped = FilePlayer(rec, loop=True)
    looped.poll(0.0)
    s = looped.poll(1.25)
    assert not s.finished and s.pose.positions[w, 0] == pytest.approx(x0 + 0.025) and looped.loops == 1


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def csv_text(header_extra="", row_extra="", rows=None):
    rec = small_recording(n=2)
    cols = ["time"] + [f"{n}_{a}" for n in rec.names for a in "xyz"]
    body = (
        rows
        if rows is not None
        else [",".join([f"{rec.times[k]}"] + [f"{v}" for v in rec.positions[k].reshape(-1)]) for k in range(2)]
    )
    return ",".join(cols) + header_extra + "\n" + "\n".join(r + row_extra for r in body) + "\n"


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda d: str(d / "missing.csv"), "does not exist"),
        (lambda d: write(d, "r.bvh", "HIERARCHY"), "unknown recording format"),
        (lambda d: write(d, "empty.csv", ""), "header row"),
        (lambda d: write(d, "t.csv", csv_text().replace("time,", "stamp,", 1)), "first column must be 'time'"),
        (lambda d: write(d, "col.csv", csv_text(",left_wrist_w", ",0")), "not <keypoint>_x|y|z"),
        (lambda d: write(d, "name.csv", csv_text(",nose_x,nose_y,nose_z", ",0,0,0")), "'nose' does not exist"),
        (lambda d: write(d, "short.csv", csv_text(rows=["0.0,1,2"])), "line 2: 3 values"),
        (lambda d: write(d, "text.csv", csv_text().replace("\n0.0,", "\n0.0,abc,", 1)), "line 2"),
        (
            lambda d: write(
                d, "nan.csv", csv_text().replace("\n0.1,", "\n0.1,nan,", 1).replace(",nan,0.0,", ",nan,", 1)
            ),
            "NaN",
        ),
        (lambda d: write(d, "order.csv", csv_text().replace("\n0.1,", "\n-0.1,", 1)), "strictly increasing"),
    ],
)
def test_bad_csv_files_name_the_file_and_the_problem(tmp_path, make, words):
    path = make(tmp_path)
    with pytest.raises(RecordingError) as e:
        PoseRecording.load(path)
    assert os.path.basename(path) in str(e.value) and words in str(e.value), str(e.value)


def test_bad_npz_files_name_the_file_and_the_problem(tmp_path):
    rec = small_recording(n=3)
    cases = {
        "missing.npz": dict(times=rec.times, names=np.array(rec.names)),
        "extra.npz": dict(times=rec.times, names=np.array(rec.names), positions=rec.positions, junk=np.zeros(2)),
        "shape.npz": dict(times=rec.times, names=np.array(rec.names), positions=rec.positions[:, :, :2]),
        "nan.npz": dict(
            times=rec.times, names=np.array(rec.names), positions=np.where(rec.positions > 0.4, np.nan, rec.positions)
        ),
        "times.npz": dict(times=rec.times[::-1], names=np.array(rec.names), positions=rec.positions),
        "names.npz": dict(times=rec.times, names=np.arange(len(rec.names)), positions=rec.positions),
        "required.npz": dict(times=rec.times, names=np.array(rec.names[:4]), positions=rec.positions[:, :4]),
    }
    words = {
        "missing.npz": "missing array(s) ['positions']",
        "extra.npz": "unknown array(s) ['junk']",
        "shape.npz": "expected (3, 12, 3)",
        "nan.npz": "NaN",
        "times.npz": "strictly increasing",
        "names.npz": "string array",
        "required.npz": "required keypoint",
    }
    for name, arrays in cases.items():
        path = str(tmp_path / name)
        np.savez(path, **arrays)
        with pytest.raises(RecordingError) as e:
            PoseRecording.load(path)
        assert name in str(e.value) and words[name] in str(e.value), str(e.value)
    garbage = write(tmp_path, "garbage.npz", "not a zip file")
    with pytest.raises(RecordingError, match="garbage.npz: not a readable NPZ"):
        PoseRecording.load(garbage)


def test_the_sample_recording_is_small_documented_and_has_a_fast_stretch():
    assert os.path.getsize(SAMPLE) < 500_000
    rec = PoseRecording.load(SAMPLE)
    fresh = fast_wave()
    np.testing.assert_allclose(rec.positions, fresh.positions, atol=1e-5)  # regenerated by its function
    assert rec.names == fresh.names and rec.duration == pytest.approx(10.0)
    w = rec.names.index("right_wrist")
    speed = np.linalg.norm(np.diff(rec.positions[:, w], axis=0), axis=1) / np.diff(rec.times)
    # smooth the 2 mm noise before judging speeds
    speed = np.convolve(speed, np.ones(9) / 9, mode="same")
    t = rec.times[1:]
    slow = speed[(t > 1.2) & (t < 3.8)].max()
    fast = speed[(t > 4.3) & (t < 5.7)].max()
    back = speed[(t > 6.2) & (t < 8.8)].max()
    assert fast > 2.0 and slow < 1.0 and back < 1.0 and fast > 2.5 * max(slow, back), (slow, fast, back)
