"""Robot state as Foxglove messages, for the viz node (no rclpy): link transforms, the robot as a
scene, the reference hands as markers and the rows of the plot channels.

Every entity is frame-locked to a link frame of the transforms, so the scene is sent once (per
subscribing client) and moves with /tf. Meshes travel embedded as binary STL.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    Log,
    LogLevel,
    ModelPrimitive,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from top_core.link_frames import Transform
from top_core.rotations import quat_wxyz_to_matrix
from top_core.visual_model import VisualGeom

TF_TOPIC = "/tf"
SCENE_TOPIC = "/robot/scene"
HANDS_TOPIC = "/reference/hands"
OPERATOR_TOPIC = "/operator/status"  # the teleop node's status: calibration, rate, staleness
SCENE_PREFIX = "robot/"  # entity id of a link's geometry: SCENE_PREFIX + link name
HAND_RADIUS = 0.03  # m, the reference hand spheres
HAND_COLORS = {"target": (0.1, 0.8, 0.2, 0.9), "source": (0.9, 0.6, 0.1, 0.6)}

# Plot channels: topic -> (title, {field: (JSON type, meaning)}). Every row also has
# "timestamp" {sec, nsec}: the stamp of the message it comes from.
PLOTS: dict[str, tuple[str, dict[str, tuple[str, str]]]] = {
    "/plots/target": (
        "top.viz.TargetPlot",
        {
            "applied_dt": ("number", "s per source interval applied at this tick (/top/target)"),
            "slow_factor": ("number", "applied_dt / 0.01: 1 = original speed"),
            "lag": ("number", "s behind the newest frame of a live source"),
            "playhead": ("number", "s of source time being executed"),
            "holding": ("boolean", "the playhead is held"),
        },
    ),
    "/plots/stability": (
        "top.viz.StabilityPlot",
        {
            "zml_distance": ("number", "m, signed ZMP-to-support-polygon distance, positive inside (null: no ZMP)"),
            "com_margin": ("number", "m, signed CoM-projection-to-polygon distance"),
            "zmp_inside": ("boolean", "the ZMP lies inside the support polygon"),
        },
    ),
    "/plots/base": (
        "top.viz.BasePlot",
        {
            "tilt": ("number", "rad between the base z axis and the world z axis"),
            "height": ("number", "m, base height in the world frame"),
            "source": ("string", "where the base pose comes from: ground_truth | imu | default"),
        },
    ),
    "/plots/sim": (
        "top.viz.SimPlot",
        {
            "fallen": ("boolean", "the simulator flags a fall"),
            "deadline_misses": ("integer", "realtime ticks that started more than one period late"),
            "watchdog_state": ("integer", "0 ok, 1 damping, 2 hold, 3 recovering"),
        },
    ),
}


def plot_schema(topic: str) -> dict:
    """The JSON schema of plot channel ``topic`` (one of PLOTS)."""
    title, fields = PLOTS[topic]
    props: dict = {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
    }
    for name, (kind, meaning) in fields.items():
        props[name] = {"type": [kind, "null"] if kind == "number" else kind, "description": meaning}
    return {"title": title, "type": "object", "properties": props}


def plot_row(topic: str, stamp_ns: int, **values) -> dict:
    """A row of plot channel ``topic``; every field of PLOTS[topic] must be given.

    NOTE: a NaN or infinite number becomes null: JSON has no NaN, and the app drops a message
    it cannot parse (the ZML distance is NaN whenever no foot touches the ground).
    """
    fields = PLOTS[topic][1]
    if set(values) != set(fields):
        raise ValueError(f"plot {topic}: got fields {sorted(values)}, expected {sorted(fields)}")
    row: dict = {"timestamp": {"sec": int(stamp_ns // 1_000_000_000), "nsec": int(stamp_ns % 1_000_000_000)}}
    for name, v in values.items():
        kind = fields[name][0]
        if kind == "number":
            v = float(v)
            row[name] = v if math.isfinite(v) else None
        elif kind == "integer":
            row[name] = int(v)
        elif kind == "boolean":
            row[name] = bool(v)
        else:
            row[name] = str(v)
    return row


def operator_log(state: str, node: str, stamp_ns: int) -> Log:
    """A Foxglove Log line of the teleop node's status text: a warning while the operator must
    stand neutral (calibrating, a refused calibration) or the stream is stale, else info."""
    waiting = "calibrating" in state or "calibration failed" in state or "stale: yes" in state
    return Log(
        timestamp=timestamp(stamp_ns),
        level=LogLevel.Warning if waiting else LogLevel.Info,
        message=state,
        name=node,
    )


def timestamp(stamp_ns: int) -> Timestamp:
    return Timestamp(int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000))


def _vec(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _quat(wxyz) -> Quaternion:
    return Quaternion(x=float(wxyz[1]), y=float(wxyz[2]), z=float(wxyz[3]), w=float(wxyz[0]))


def _pose(position, wxyz) -> Pose:
    return Pose(position=_vec(position), orientation=_quat(wxyz))


def _color(rgba) -> Color:
    return Color(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def frame_transforms(transforms: Iterable[Transform], stamp_ns: int) -> FrameTransforms:
    t = timestamp(stamp_ns)
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=t,
                parent_frame_id=x.parent,
                child_frame_id=x.child,
                translation=_vec(x.translation),
                rotation=_quat(x.rotation),
            )
            for x in transforms
        ]
    )


_STL_TRIANGLE = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


def stl(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """Binary STL of a triangle mesh: vertices (V, 3) m, faces (F, 3) vertex indices."""
    tri = np.asarray(vertices, dtype=np.float32)[np.asarray(faces)]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    records = np.zeros(len(tri), dtype=_STL_TRIANGLE)
    records["normal"] = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    records["vertices"] = tri
    header = b"top_bringup.foxglove_scene".ljust(80, b" ")
    return header + np.uint32(len(tri)).tobytes() + records.tobytes()


def robot_scene(geoms: Sequence[VisualGeom], stamp_ns: int = 0) -> SceneUpdate:
    """One frame-locked entity per link that has visual geoms (id SCENE_PREFIX + link)."""
    by_body: dict[str, list[VisualGeom]] = {}
    for g in geoms:
        by_body.setdefault(g.body, []).append(g)
    entities = []
    for body, items in by_body.items():
        models, cubes, spheres, cylinders = [], [], [], []
        for g in items:
            pose, color, s = _pose(g.position, g.orientation), _color(g.rgba), g.size
            if g.shape == "mesh":
                assert g.vertices is not None and g.faces is not None
                models.append(
                    ModelPrimitive(
                        pose=pose,
                        scale=Vector3(x=1.0, y=1.0, z=1.0),
                        color=color,
                        override_color=True,
                        media_type="model/stl",
                        data=stl(g.vertices, g.faces),
                    )
                )
            elif g.shape == "box":
                cubes.append(CubePrimitive(pose=pose, size=_vec(2 * s), color=color))
            elif g.shape in ("sphere", "ellipsoid"):
                axes = s if g.shape == "ellipsoid" else s[[0, 0, 0]]
                spheres.append(SpherePrimitive(pose=pose, size=_vec(2 * axes), color=color))
            else:  # cylinder, capsule (its two end caps as spheres)
                d = 2 * s[0]
                cylinders.append(
                    CylinderPrimitive(
                        pose=pose, size=Vector3(x=d, y=d, z=2 * s[1]), bottom_scale=1.0, top_scale=1.0, color=color
                    )
                )
                if g.shape == "capsule":
                    axis = quat_wxyz_to_matrix(g.orientation)[:, 2] * s[1]
                    spheres += [
                        SpherePrimitive(
                            pose=_pose(g.position + k * axis, g.orientation), size=Vector3(x=d, y=d, z=d), color=color
                        )
                        for k in (-1.0, 1.0)
                    ]
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_ns),
                frame_id=body,
                id=SCENE_PREFIX + body,
                frame_locked=True,
                models=models,
                cubes=cubes,
                spheres=spheres,
                cylinders=cylinders,
            )
        )
    return SceneUpdate(entities=entities)


def hand_markers(hands: Mapping[str, np.ndarray], frame_id: str, stamp_ns: int) -> SceneUpdate:
    """Reference hands: per kind ("target", "source"), the (2, 3) left and right palm positions
    (m, in ``frame_id``) as two spheres, entity id "reference_hands/<kind>"."""
    entities = []
    for kind, positions in hands.items():
        if kind not in HAND_COLORS:
            raise ValueError(f"reference hands kind {kind!r} is not one of {sorted(HAND_COLORS)}")
        d = 2 * HAND_RADIUS
        spheres = [
            SpherePrimitive(
                pose=_pose(p, (1.0, 0.0, 0.0, 0.0)), size=Vector3(x=d, y=d, z=d), color=_color(HAND_COLORS[kind])
            )
            for p in np.asarray(positions)
        ]
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_ns),
                frame_id=frame_id,
                id=f"reference_hands/{kind}",
                frame_locked=True,
                spheres=spheres,
            )
        )
    return SceneUpdate(entities=entities)
