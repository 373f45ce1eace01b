"""The robot's visual geoms and its URDF against the MuJoCo model they come from."""

import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from top_core.link_frames import BasePose, LinkFrames, quat_mul
from top_core.robots import get_robot
from top_core.rotations import quat_wxyz_to_matrix
from top_core.visual_model import robot_urdf, visual_geoms


@pytest.fixture(scope="module")
def frames():
    return LinkFrames.for_robot(get_robot())


@pytest.fixture(scope="module")
def urdf(frames):
    return ET.fromstring(robot_urdf(frames.rm))


def _rpy_matrix(rpy):
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _origin(el):
    o = el.find("origin")
    return (np.array([float(v) for v in o.get("xyz").split()]), _rpy_matrix([float(v) for v in o.get("rpy").split()]))


def _binary_stl_vertices(path):
    data = open(path, "rb").read()
    n = int(np.frombuffer(data[80:84], "<u4")[0])
    rec = np.frombuffer(data[84 : 84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return rec["v"].reshape(-1, 3).astype(np.float64)


def test_visual_geoms_are_the_non_colliding_meshes_of_every_link(frames):
    model = frames.rm.model
    geoms = visual_geoms(model)
    assert geoms and {g.body for g in geoms} == set(frames.links) - {"world"}
    for g in geoms:
        assert g.shape == "mesh" and g.mesh and g.vertices.shape[1] == 3 and g.faces.shape[1] == 3
        assert g.faces.min() >= 0 and g.faces.max() < len(g.vertices)
        assert np.all((g.rgba >= 0) & (g.rgba <= 1)) and abs(np.linalg.norm(g.orientation) - 1) < 1e-9


def test_urdf_links_and_joints_match_the_transforms(frames, urdf):
    robot = frames.robot
    assert urdf.get("name") == robot.name
    assert [link.get("name") for link in urdf.findall("link")] == list(frames.links)
    joints = urdf.findall("joint")
    revolute = {j.get("name"): j for j in joints if j.get("type") == "revolute"}
    assert sorted(revolute) == sorted(robot.joint_names)
    assert all(j.get("type") in ("revolute", "fixed") for j in joints)
    for name, j in revolute.items():
        spec = robot.joints[robot.joint_index(name)]
        lim = j.find("limit")
        assert (float(lim.get("lower")), float(lim.get("upper"))) == pytest.approx((spec.lower, spec.upper))
    # at q = 0 each joint's origin is its child's transform in the parent frame
    tree = {
        t.child: t
        for t in frames.transforms(
            np.zeros(robot.num_joints), BasePose(np.zeros(3), np.array([1.0, 0, 0, 0]), "default")
        )
    }
    assert len(joints) == len(tree) - 1  # every link but the base hangs on a joint
    for j in joints:
        child = j.find("child").get("link")
        assert j.find("parent").get("link") == tree[child].parent
        xyz, rot = _origin(j)
        np.testing.assert_allclose(xyz, tree[child].translation, atol=1e-7)
        np.testing.assert_allclose(rot, quat_wxyz_to_matrix(tree[child].rotation), atol=1e-7)


def test_urdf_meshes_are_the_model_files_placed_where_the_model_draws_them(frames, urdf):
    geoms = {g.body: g for g in visual_geoms(frames.rm.model)}
    checked = 0
    for link in urdf.findall("link"):
        visual = link.find("visual")
        if visual is None:
            continue
        url = visual.find("geometry/mesh").get("filename")
        assert url.startswith("file://") and os.path.isfile(url[len("file://") :])
        g = geoms[link.get("name")]
        if not url.endswith(f"/{g.mesh}.STL") or checked >= 3:
            continue
        # the file's vertices placed by the URDF origin = the compiled vertices placed by the geom pose
        xyz, rot = _origin(visual)
        from_file = _binary_stl_vertices(url[len("file://") :]) @ rot.T + xyz
        from_model = g.vertices.astype(np.float64) @ quat_wxyz_to_matrix(g.orientation).T + g.position
        lo, hi = from_model.min(axis=0), from_model.max(axis=0)
        np.testing.assert_allclose(from_file.min(axis=0), lo, atol=1e-5)
        np.testing.assert_allclose(from_file.max(axis=0), hi, atol=1e-5)
        checked += 1
    assert checked == 3


def test_quat_mul_composes_rotations():
    a, b = np.array([np.cos(0.3), np.sin(0.3), 0, 0]), np.array([np.cos(0.2), 0, 0, np.sin(0.2)])
    np.testing.assert_allclose(
        quat_wxyz_to_matrix(quat_mul(a, b)), quat_wxyz_to_matrix(a) @ quat_wxyz_to_matrix(b), atol=1e-12
    )
