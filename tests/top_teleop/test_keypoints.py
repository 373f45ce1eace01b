"""Keypoint names (SMPL and common aliases) and pose validation."""

import numpy as np
import pytest

from top_core.errors import UnknownNameError
from top_teleop.keypoints import REQUIRED, SMPL_NAMES, KeypointError, canonical_name, make_pose
from top_teleop.skeleton import OperatorSkeleton


@pytest.mark.parametrize(
    "raw, canon",
    [
        ("left_shoulder", "left_shoulder"),
        ("L_Shoulder", "left_shoulder"),
        ("LeftShoulder", "left_shoulder"),
        ("left-shoulder", "left_shoulder"),
        ("Left Shoulder", "left_shoulder"),
        ("shoulder_l", "left_shoulder"),
        ("R_Elbow", "right_elbow"),
        ("rightElbow", "right_elbow"),
        ("RWrist", "right_wrist"),
        ("l_wrist", "left_wrist"),
        ("left_palm", "left_hand"),
        ("R_Hand", "right_hand"),
        ("L_Collar", "left_collar"),
        ("left_clavicle", "left_collar"),
        ("torso", "spine3"),
        ("Spine3", "spine3"),
        ("spine_3", "spine3"),
        ("chest", "spine3"),
        ("Pelvis", "pelvis"),
        ("hips", "pelvis"),
        ("root", "pelvis"),
        ("Neck", "neck"),
        ("HEAD", "head"),
        ("L_Hip", "left_hip"),
    ],
)
def test_aliases_map_to_smpl_names(raw, canon):
    assert canonical_name(raw) == canon


def test_every_smpl_name_is_its_own_canonical_name():
    assert [canonical_name(n) for n in SMPL_NAMES] == list(SMPL_NAMES)


@pytest.mark.parametrize("bad", ["nose", "left", "left_torso", "head_l", "", "wrist", 7])
def test_unknown_names_list_the_valid_ones(bad):
    with pytest.raises(UnknownNameError) as e:
        canonical_name(bad)
    assert "left_wrist" in str(e.value) and repr(bad) in str(e.value)


def good():
    p = OperatorSkeleton().neutral()
    return list(p.names), p.positions.copy()


def test_make_pose_canonicalises_and_copies():
    names, pos = good()
    names = [n.replace("left_", "L_").replace("right_", "R_") for n in names]
    p = make_pose(names, pos)
    assert set(REQUIRED) <= set(p.names)
    pos[0, 0] = 99.0
    assert p.positions[0, 0] != 99.0
    with pytest.raises(ValueError):
        p.positions[0, 0] = 1.0


@pytest.mark.parametrize(
    "mutate, reason, words",
    [
        (lambda n, p: (n, np.vstack([p, p[:1]])), "schema", "shape"),
        (lambda n, p: (n[:-1] + ["L_Wrist"], p), "duplicate_keypoint", "twice"),
        (
            lambda n, p: ([x for x in n if x != "right_elbow"], p[[i for i, x in enumerate(n) if x != "right_elbow"]]),
            "missing_keypoint",
            "right_elbow",
        ),
        (lambda n, p: (n, np.where(np.arange(len(n))[:, None] == 3, np.nan, p)), "non_finite", "head"),
        (lambda n, p: (n, np.where(np.arange(len(n))[:, None] == 3, np.inf, p)), "non_finite", "head"),
        (lambda n, p: (n, p + np.array([10.0, 0, 0])), "out_of_range", "farther"),
        (lambda n, p: (n + ["nose"], np.vstack([p, p[:1]])), "unknown_keypoint", "nose"),
    ],
)
def test_invalid_poses_say_what_is_wrong(mutate, reason, words):
    names, pos = mutate(*good())
    with pytest.raises(KeypointError) as e:
        make_pose(names, pos)
    assert e.value.reason == reason and words in str(e.value)


def test_unknown_names_can_be_ignored_and_orientations_checked():
    names, pos = good()
    p = make_pose(names + ["nose"], np.vstack([pos, [[0.1, 0, 0.7]]]), ignore_unknown=True)
    assert "nose" not in p.names and len(p.names) == len(names)
    ori = np.zeros((len(names), 4))
    ori[names.index("left_hand")] = [0, 0, 0, 2.0]  # not unit
    with pytest.raises(KeypointError) as e:
        make_pose(names, pos, ori)
    assert e.value.reason == "bad_quaternion" and "left_hand" in str(e.value)
    ori[names.index("left_hand")] = [0, 0, 0, 1.0]
    p = make_pose(names, pos, ori)
    assert p.orientation("left_hand").tolist() == [0, 0, 0, 1.0] and p.orientation("right_hand") is None
    with pytest.raises(KeypointError) as e:
        make_pose(names, pos, confidence=[1.5] * len(names))
    assert e.value.reason == "bad_confidence"
    with pytest.raises(KeypointError) as e:
        make_pose(names, pos, time=float("nan"))
    assert e.value.reason == "non_finite"


def test_smpl_names_are_their_own_canonical_names():
    from top_teleop.keypoints import SMPL_NAMES, canonical_names, naming_convention

    assert naming_convention(SMPL_NAMES) == "smpl"
    assert canonical_names(list(SMPL_NAMES)) == (list(SMPL_NAMES), list(range(24)))


def test_smpl_h_bone_names_are_read_as_smpl_h_defines_them():
    """SMPL-H's Torso is spine1 (then Spine, Chest), its Thorax the collar, its Toe the foot:
    index for index the SMPL joints; its finger joints are accepted and dropped."""
    from top_teleop.keypoints import SMPL_NAMES, SMPLH_BONE_NAMES, canonical_names, naming_convention

    assert naming_convention(SMPLH_BONE_NAMES) == "smpl_h"
    fingers = [
        f"{s}_{f}{k}" for s in ("L", "R") for f in ("Index", "Middle", "Pinky", "Ring", "Thumb") for k in (1, 2, 3)
    ]
    canon, kept = canonical_names(list(SMPLH_BONE_NAMES) + fingers)
    assert canon == list(SMPL_NAMES) and kept == list(range(24))
    assert canonical_names(["L_Thorax", "R_Thorax", "L_Shoulder"])[0] == [
        "left_collar",
        "right_collar",
        "left_shoulder",
    ]


def test_smpl_x_joint_names_keep_the_body_and_drop_jaw_eyes_and_fingers():
    from top_teleop.keypoints import SMPL_NAMES, canonical_names, naming_convention

    body = list(SMPL_NAMES[:22])  # SMPL-X: SMPL's first 22, then jaw, eyes and 30 finger joints
    extra = ["jaw", "left_eye_smplhf", "right_eye_smplhf"] + [
        f"{s}_{f}{k}"
        for s in ("left", "right")
        for f in ("index", "middle", "pinky", "ring", "thumb")
        for k in (1, 2, 3)
    ]
    names = body + extra
    assert len(names) == 55 and naming_convention(names) == "smpl"
    assert canonical_names(names) == (body, list(range(22)))


def test_generic_aliases_still_read_torso_as_the_upper_spine():
    """Without SMPL-H's bone names around it, "torso" keeps the generic meaning (spine3)."""
    from top_teleop.keypoints import canonical_names

    assert canonical_names(["pelvis", "torso", "left_shoulder"])[0] == ["pelvis", "spine3", "left_shoulder"]
