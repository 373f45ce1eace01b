"""Robot state -> Foxglove messages (top_bringup.foxglove_scene), decoded the way the app
decodes them: protobuf from the schema each message type advertises."""

import json

import numpy as np
import pytest
from foxglove.messages import FrameTransforms, SceneUpdate

from tests.graph.foxglove_client import protobuf_decoder
from top_bringup import foxglove_scene as fx
from top_core.link_frames import BasePose, LinkFrames
from top_core.robots import get_robot
from top_core.visual_model import VisualGeom, visual_geoms


def _decode(cls, msg):
    schema = cls.get_schema()
    return protobuf_decoder(schema.name, schema.data)(msg.encode())


@pytest.fixture(scope="module")
def frames():
    return LinkFrames.for_robot(get_robot())


def test_frame_transforms_carry_every_link_and_the_stamp(frames):
    base = BasePose(np.array([0.1, 0.2, 0.8]), np.array([np.cos(0.2), 0.0, 0.0, np.sin(0.2)]), "ground_truth")
    tree = frames.transforms(frames.robot.default_positions, base)
    msg = _decode(FrameTransforms, fx.frame_transforms(tree, 3_250_000_000))
    assert [t.child_frame_id for t in msg.transforms] == list(frames.links)
    first = msg.transforms[0]
    assert (first.parent_frame_id, first.timestamp.seconds, first.timestamp.nanos) == ("world", 3, 250_000_000)
    assert (first.translation.x, first.translation.y, first.translation.z) == pytest.approx(tuple(base.position))
    q = first.rotation
    assert (q.w, q.x, q.y, q.z) == pytest.approx(tuple(base.orientation))


def test_stl_holds_the_triangles():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float32)
    faces = np.array([[0, 1, 2], [0, 1, 3]])
    data = fx.stl(vertices, faces)
    assert len(data) == 84 + 50 * 2 and int(np.frombuffer(data[80:84], "<u4")[0]) == 2
    rec = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    np.testing.assert_array_equal(rec["v"], vertices[faces])
    np.testing.assert_allclose(rec["n"], [[0, 0, 1], [0, -1, 0]])


def test_robot_scene_is_one_frame_locked_entity_per_link(frames):
    geoms = visual_geoms(frames.rm.model)
    msg = _decode(SceneUpdate, fx.robot_scene(geoms, 5))
    assert sorted(e.id for e in msg.entities) == sorted(fx.SCENE_PREFIX + b for b in {g.body for g in geoms})
    for e in msg.entities:
        assert e.frame_id == e.id[len(fx.SCENE_PREFIX) :] and e.frame_locked
        assert e.models and all(m.media_type == "model/stl" and len(m.data) > 84 for m in e.models)
    meshes = sum(len(e.models) for e in msg.entities)
    assert meshes == len(geoms)


def test_primitives_become_cubes_spheres_and_cylinders():
    def geom(shape, size):
        return VisualGeom(
            body="b",
            shape=shape,
            position=np.zeros(3),
            orientation=np.array([1.0, 0, 0, 0]),
            size=np.array(size),
            rgba=np.array([1.0, 0.0, 0.0, 1.0]),
        )

    msg = _decode(
        SceneUpdate,
        fx.robot_scene([geom("box", [0.1, 0.2, 0.3]), geom("sphere", [0.05, 0, 0]), geom("capsule", [0.02, 0.1, 0])]),
    )
    (e,) = msg.entities
    assert (e.cubes[0].size.x, e.cubes[0].size.y, e.cubes[0].size.z) == pytest.approx((0.2, 0.4, 0.6))
    assert len(e.spheres) == 3 and len(e.cylinders) == 1  # the sphere and the capsule's two caps
    assert e.cylinders[0].size.z == pytest.approx(0.2)
    assert sorted(s.pose.position.z for s in e.spheres) == pytest.approx([-0.1, 0.0, 0.1])


def test_hand_markers_are_two_spheres_per_kind(frames):
    hands = {"target": frames.hand_positions(frames.robot.default_positions), "source": np.zeros((2, 3))}
    msg = _decode(SceneUpdate, fx.hand_markers(hands, "pelvis", 7))
    assert sorted(e.id for e in msg.entities) == ["reference_hands/source", "reference_hands/target"]
    target = next(e for e in msg.entities if e.id.endswith("target"))
    assert target.frame_id == "pelvis" and target.frame_locked and len(target.spheres) == 2
    got = [(s.pose.position.x, s.pose.position.y, s.pose.position.z) for s in target.spheres]
    np.testing.assert_allclose(got, hands["target"])
    with pytest.raises(ValueError, match="'elbow' is not one of"):
        fx.hand_markers({"elbow": np.zeros((2, 3))}, "pelvis", 0)


def test_plot_rows_are_valid_json_with_null_for_nan():
    row = fx.plot_row("/plots/stability", 1_500_000_001, zml_distance=float("nan"), com_margin=0.04, zmp_inside=False)
    assert json.loads(json.dumps(row, allow_nan=False)) == {
        "timestamp": {"sec": 1, "nsec": 500_000_001},
        "zml_distance": None,
        "com_margin": 0.04,
        "zmp_inside": False,
    }
    with pytest.raises(ValueError, match="expected"):
        fx.plot_row("/plots/stability", 0, zml_distance=0.0)
    for topic, (title, fields) in fx.PLOTS.items():
        schema = fx.plot_schema(topic)
        assert schema["title"] == title and set(schema["properties"]) == {"timestamp", *fields}
