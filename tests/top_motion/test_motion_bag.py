"""Motion bags: round trip, loader, definitions in the bag, atomic writes, and every bad input."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from motion_helpers import UPPER, sine_clip, small_bag

from top_core.errors import BagError
from top_motion import bag as motion_bag
from top_motion.bag import (
    CLIP_INFO_TOPIC,
    MOTION_TOPIC,
    MOTION_TYPE,
    STRING_TYPE,
    AtomicBagWriter,
    MotionBag,
    bag_info,
    frame_message,
    load_clips,
    typestore,
    write_clips,
)


def mcap_file(bag: Path) -> Path:
    (f,) = list(bag.glob("*.mcap"))
    return f


def test_round_trip_keeps_every_value_and_the_metadata(tmp_path):
    clips = [sine_clip("X/wave/00", 150), sine_clip("X/wave/01", 60, amplitude=0.5)]
    summary = write_clips(tmp_path / "bag", clips, dataset={"set": "X", "seed": 3})
    assert (summary.clips, summary.frames) == (2, 210)
    back = load_clips(tmp_path / "bag")
    assert [c.source_id for c in back] == ["X/wave/00", "X/wave/01"]
    for a, b in zip(clips, back, strict=True):
        assert b.joint_names == UPPER and b.category == "wave"
        assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
        assert b.metadata["note"] == "test" and b.metadata["frames"] == a.frames
    info = bag_info(tmp_path / "bag")
    assert info["frames"] == 210 and info["clips"] == 2 and info["categories"] == {"wave": 2}
    assert info["dataset"]["set"] == "X" and info["dataset"]["seed"] == 3
    assert info["dataset"]["joint_names"] == list(UPPER)


def test_frames_carry_the_message_invariants(tmp_path):
    small_bag(tmp_path / "bag", lengths=(30, 20))
    with MotionBag(tmp_path / "bag", expected_joints=UPPER) as bag:
        frames = list(bag.frames())
    assert len(frames) == 50
    assert [f.frame_index for f in frames] == list(range(30)) + list(range(20))
    assert [f.last_frame for f in frames].count(True) == 2 and frames[29].last_frame and frames[-1].last_frame
    assert frames[5].source_time == pytest.approx(0.05)
    assert np.all(np.diff([f.timestamp_ns for f in frames]) == 10_000_000)
    assert np.array_equal(frames[0].base_orientation_6d, [1, 0, 0, 0, 1, 0])


def test_message_definitions_travel_in_the_bag(tmp_path):
    from mcap.reader import make_reader

    small_bag(tmp_path / "bag")
    with open(mcap_file(tmp_path / "bag"), "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {MOTION_TYPE, STRING_TYPE}
    text = schemas[MOTION_TYPE].data.decode()
    assert schemas[MOTION_TYPE].encoding == "ros2msg"
    assert "float64[6] base_orientation_6d" in text and "MSG: std_msgs/Header" in text
    assert {c.topic for c in summary.channels.values()} == {MOTION_TOPIC, CLIP_INFO_TOPIC}
    meta = (tmp_path / "bag" / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in meta and "top_motion" in meta


def test_hash_matches_the_built_interface():
    built = Path(os.environ.get("TOP_ROOT", ".")) / "ros_ws/install/top_msgs/share/top_msgs/msg/MotionFrame.json"
    assert built.is_file(), f"{built} missing: make setup builds top_msgs"
    hashes = [h["hash_string"] for h in json.loads(built.read_text())["type_hashes"]]
    assert typestore().hash_rihs01(MOTION_TYPE) == hashes[0]


def test_writing_is_reproducible_and_compressed(tmp_path):
    clips = [sine_clip("X/wave/00", 400)]
    write_clips(tmp_path / "a" / "bag", clips)
    write_clips(tmp_path / "b" / "bag", clips)
    assert mcap_file(tmp_path / "a" / "bag").read_bytes() == mcap_file(tmp_path / "b" / "bag").read_bytes()
    write_clips(tmp_path / "raw", clips, compress=False)
    assert motion_bag.bag_size(tmp_path / "a" / "bag") < 0.5 * motion_bag.bag_size(tmp_path / "raw")


def test_an_interrupted_write_leaves_no_bag(tmp_path):
    def clips():
        yield sine_clip("X/wave/00", 50)
        raise KeyboardInterrupt  # the user pressed Ctrl-C half-way

    with pytest.raises(KeyboardInterrupt):
        write_clips(tmp_path / "bag", clips())
    assert list(tmp_path.iterdir()) == []


def test_an_existing_bag_is_not_overwritten(tmp_path):
    small_bag(tmp_path / "bag")
    with pytest.raises(BagError, match="already exists"):
        small_bag(tmp_path / "bag")
    write_clips(tmp_path / "bag", [sine_clip("X/wave/09", 20)], overwrite=True)
    assert [c.source_id for c in load_clips(tmp_path / "bag")] == ["X/wave/09"]


def test_joints_in_another_order_are_reordered(tmp_path):
    c = sine_clip("X/wave/00", 40)
    perm = np.random.default_rng(0).permutation(len(UPPER))
    shuffled = type(c)(
        c.source_id, c.category, tuple(UPPER[i] for i in perm), c.positions[:, perm], c.velocities[:, perm]
    )
    write_clips(tmp_path / "bag", [shuffled])
    (back,) = load_clips(tmp_path / "bag")
    assert back.joint_names == UPPER and np.array_equal(back.positions, c.positions)


# ---------------------------------------------------------------- bad input: BagError naming file, topic, problem
def assert_bag_error(path, match, **kwargs):
    with pytest.raises(BagError) as e:
        load_clips(path, **kwargs)
    text = str(e.value)
    assert str(path) in text and "topic /reference/" in text, text
    assert match in text, text
    return text


def test_missing_bag(tmp_path):
    assert_bag_error(tmp_path / "nothing", "does not exist")


def test_folder_without_metadata(tmp_path):
    small_bag(tmp_path / "bag")
    (tmp_path / "bag" / "metadata.yaml").unlink()
    assert_bag_error(tmp_path / "bag", "no metadata.yaml")


def test_truncated_bag(tmp_path):
    small_bag(tmp_path / "bag")
    f = mcap_file(tmp_path / "bag")
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    assert_bag_error(tmp_path / "bag", "truncated or corrupted")


def test_corrupted_bag(tmp_path):
    small_bag(tmp_path / "bag", lengths=(300,))
    f = mcap_file(tmp_path / "bag")
    data = bytearray(f.read_bytes())
    rng = np.random.default_rng(1)
    for i in rng.integers(len(data) // 4, len(data) // 2, 16):
        data[i] ^= 0xFF
    f.write_bytes(bytes(data))
    assert_bag_error(tmp_path / "bag", "corrupted")


def test_missing_topic(tmp_path):
    small_bag(tmp_path / "bag")
    text = assert_bag_error(tmp_path / "bag", "topic missing", topic="/reference/other")
    assert "/reference/motion" in text  # lists what the bag has


def test_wrong_message_type(tmp_path):
    store = typestore()
    with AtomicBagWriter(tmp_path / "bag") as w:
        conn = w.add_topic(MOTION_TOPIC, STRING_TYPE)
        w.write(conn, 1, store.serialize_cdr(store.types[STRING_TYPE](data="hello"), STRING_TYPE))
    assert_bag_error(tmp_path / "bag", "wrong message type 'std_msgs/msg/String'")


def test_joint_names_that_do_not_match_the_robot(tmp_path):
    names = ("waist_yaw_joint",) + tuple(f"arm_{i}_joint" for i in range(14))
    write_clips(tmp_path / "bag", [sine_clip("X/wave/00", 20, names=names)])
    text = assert_bag_error(tmp_path / "bag", "joint names do not match the robot")
    assert "arm_0_joint" in text and "left_elbow_joint" in text


def test_missing_joint(tmp_path):
    write_clips(tmp_path / "bag", [sine_clip("X/wave/00", 20, names=UPPER[:-1])])
    assert_bag_error(tmp_path / "bag", "missing ['right_wrist_yaw_joint']")


def test_non_finite_values(tmp_path):
    store = typestore()
    with AtomicBagWriter(tmp_path / "bag") as w:
        conn = w.add_topic(MOTION_TOPIC, MOTION_TYPE)
        pos = np.zeros(len(UPPER))
        pos[3] = np.nan
        msg = frame_message(
            store,
            stamp_ns=1,
            source_id="X/wave/00",
            frame_index=0,
            source_time=0.0,
            last_frame=True,
            joint_names=UPPER,
            position=pos,
            velocity=np.zeros(len(UPPER)),
        )
        w.write(conn, 1, store.serialize_cdr(msg, MOTION_TYPE))
    assert_bag_error(tmp_path / "bag", "NaN")


def test_empty_bag(tmp_path):
    with AtomicBagWriter(tmp_path / "bag") as w:
        w.add_topic(MOTION_TOPIC, MOTION_TYPE)
    assert_bag_error(tmp_path / "bag", "no frames")


def test_a_clip_cut_short_is_detected(tmp_path):
    """A bag rewritten without its last frames (a recording stopped early) fails the checks."""
    small_bag(tmp_path / "full", lengths=(60,))
    store = typestore()
    with MotionBag(tmp_path / "full") as bag, AtomicBagWriter(tmp_path / "cut") as w:
        info = bag.clip_infos()
        conn_info = w.add_topic(CLIP_INFO_TOPIC, STRING_TYPE)
        w.write(
            conn_info,
            bag.start_ns,
            store.serialize_cdr(store.types[STRING_TYPE](data=json.dumps(info[0])), STRING_TYPE),
        )
        conn = w.add_topic(MOTION_TOPIC, MOTION_TYPE)
        for f in list(bag.frames(keep_raw=True))[:40]:
            w.write(conn, f.timestamp_ns, f.raw)
    assert_bag_error(tmp_path / "cut", "40 frames, its clip_info says 60")


def test_a_changed_value_fails_the_clip_checksum(tmp_path):
    """Damage that the container cannot see (one mantissa bit of one angle) is caught by crc32."""
    import struct

    clip = sine_clip("X/wave/00", 100)
    write_clips(tmp_path / "bag", [clip], compress=False)
    f = mcap_file(tmp_path / "bag")
    data = bytearray(f.read_bytes())
    at = data.find(struct.pack("<d", clip.positions[50, 7]))
    assert at > 0
    data[at] ^= 0x01
    f.write_bytes(bytes(data))
    assert_bag_error(tmp_path / "bag", "crc32")


def test_fast_frame_decoder_agrees_with_rosbags(tmp_path):
    from top_motion.bag.cdr import FastFrameParser

    clips = [sine_clip("X/wave/00", 30), sine_clip("Y/other/01", 20, names=UPPER[::-1])]
    write_clips(tmp_path / "bag", clips)
    store, fast = typestore(), FastFrameParser()
    with MotionBag(tmp_path / "bag") as bag:
        for f in bag.frames(keep_raw=True):
            m = store.deserialize_cdr(f.raw, MOTION_TYPE)
            p = fast.parse(f.raw)
            assert p[:6] == (m.source_id, m.frame_index, m.source_time, m.live, m.last_frame, tuple(m.joint_names))
            for a, b in zip(p[6:], (m.position, m.velocity, m.base_orientation_6d, m.root_position), strict=True):
                assert np.array_equal(a, b)
    assert fast.parse(b"\x00\x01\x00\x00garbage") is None


def test_an_empty_folder_is_a_place_to_write_a_bag(tmp_path):
    (tmp_path / "empty").mkdir()  # what `mktemp -d` hands a user
    small_bag(tmp_path / "empty")
    assert len(load_clips(tmp_path / "empty")) == 2
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    with pytest.raises(BagError, match="not empty"):
        small_bag(tmp_path / "full")
    assert (tmp_path / "full" / "notes.txt").read_text() == "mine"
