"""What the robot looks like, for viewers: its visual geoms (meshes and primitives, in their
body frames) and a URDF of the same model, built from the MuJoCo model in code (no ROS).

Visual geoms are the ones that never collide (contype and conaffinity 0: Menagerie's "visual"
class); a model without any draws its collision geoms instead. The URDF has one link per body
(the model's body names, so it matches the transforms of :mod:`top_core.link_frames`), a
revolute joint per hinge and a fixed joint per welded body; its meshes point at the model's own
mesh files (``file://`` URLs: a viewer on this machine loads them).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

from top_core.errors import ConfigError, UnknownNameError
from top_core.link_frames import quat_conj, quat_mul
from top_core.model import RobotModel, build_spec
from top_core.rotations import quat_wxyz_to_matrix

SHAPES = {
    mujoco.mjtGeom.mjGEOM_MESH: "mesh",
    mujoco.mjtGeom.mjGEOM_BOX: "box",
    mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
    mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder",
    mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule",
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: "ellipsoid",
}


@dataclass(frozen=True)
class VisualGeom:
    """One drawable geom in its body's frame.

    ``size`` is MuJoCo's geom_size: half-extents (box), radius (sphere), radius and half-length
    (cylinder, capsule), semi-axes (ellipsoid). A mesh carries its vertices (V, 3) m in the geom
    frame and triangles (F, 3) as vertex indices.
    """

    body: str
    shape: str
    position: np.ndarray  # (3,) m, in the body frame
    orientation: np.ndarray  # (4,) w, x, y, z
    size: np.ndarray  # (3,)
    rgba: np.ndarray  # (4,) in [0, 1]
    mesh: str = ""
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


def _rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    mat = int(model.geom_matid[g])
    return np.array(model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g], dtype=np.float64)


def _drawn_geoms(model: mujoco.MjModel) -> list[int]:
    on_robot = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and int(model.geom_type[g]) in SHAPES]
    visual = [g for g in on_robot if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0]
    return visual or on_robot


def visual_geoms(model: mujoco.MjModel) -> list[VisualGeom]:
    """The geoms that draw the robot (see the module docstring), in geom order."""
    out = []
    for g in _drawn_geoms(model):
        shape = SHAPES[mujoco.mjtGeom(int(model.geom_type[g]))]
        vertices = faces = None
        mesh = ""
        if shape == "mesh":
            k = int(model.geom_dataid[g])
            mesh = model.mesh(k).name
            va, vn = model.mesh_vertadr[k], model.mesh_vertnum[k]
            fa, fn = model.mesh_faceadr[k], model.mesh_facenum[k]
            vertices = np.array(model.mesh_vert[va : va + vn], dtype=np.float32)
            faces = np.array(model.mesh_face[fa : fa + fn], dtype=np.int32)
        out.append(
            VisualGeom(
                body=model.body(int(model.geom_bodyid[g])).name,
                shape=shape,
                position=np.array(model.geom_pos[g]),
                orientation=np.array(model.geom_quat[g]),
                size=np.array(model.geom_size[g]),
                rgba=_rgba(model, g),
                mesh=mesh,
                vertices=vertices,
                faces=faces,
            )
        )
    return out


def _rpy(quat_wxyz: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation."""
    r = quat_wxyz_to_matrix(quat_wxyz)
    pitch = math.asin(float(np.clip(-r[2, 0], -1.0, 1.0)))
    if abs(r[2, 0]) < 1.0 - 1e-9:
        return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])
    return 0.0, pitch, math.atan2(-r[0, 1], r[1, 1])  # gimbal lock: yaw takes all of it


def _clean(values) -> np.ndarray:
    """Round-off (|v| < 1e-12) to 0, and -0 to 0, so that the file reads as the model does."""
    a = np.asarray(values, dtype=np.float64)
    return np.where(np.abs(a) < 1e-12, 0.0, a) + 0.0


def _origin(pos, quat) -> str:
    roll, pitch, yaw = _clean(_rpy(np.asarray(quat)))
    p = _clean(pos)
    return f'<origin xyz="{p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" rpy="{roll:.9g} {pitch:.9g} {yaw:.9g}"/>'


def _geometry(
    model: mujoco.MjModel, g: int, mesh_files: dict[str, tuple[str, np.ndarray]]
) -> tuple[str, np.ndarray, np.ndarray]:
    """(URDF <geometry>, position, orientation in the body frame) of geom ``g``."""
    pos, quat, size = np.array(model.geom_pos[g]), np.array(model.geom_quat[g]), model.geom_size[g]
    shape = SHAPES[mujoco.mjtGeom(int(model.geom_type[g]))]
    if shape == "mesh":
        k = int(model.geom_dataid[g])
        name = model.mesh(k).name
        # NOTE: MuJoCo moves a mesh to its centroid and principal axes when compiling
        # (vertex = R^T (file vertex - p), (p, R) = mesh_pos, mesh_quat); the file's frame is
        # the geom frame composed with that offset undone.
        mquat = np.array(model.mesh_quat[k])
        pos = pos - quat_wxyz_to_matrix(quat) @ quat_wxyz_to_matrix(mquat).T @ model.mesh_pos[k]
        quat = quat_mul(quat, quat_conj(mquat))
        file_path, scale = mesh_files[name]
        return (
            (
                f'<mesh filename={quoteattr("file://" + file_path)} scale="{scale[0]:.9g} {scale[1]:.9g} '
                f'{scale[2]:.9g}"/>'
            ),
            pos,
            quat,
        )
    if shape == "box":
        return f'<box size="{2 * size[0]:.9g} {2 * size[1]:.9g} {2 * size[2]:.9g}"/>', pos, quat
    if shape in ("cylinder", "capsule"):  # NOTE: URDF has no capsule; its cylinder part stands for it
        return f'<cylinder radius="{size[0]:.9g}" length="{2 * size[1]:.9g}"/>', pos, quat
    return f'<sphere radius="{max(size):.9g}"/>', pos, quat  # sphere; an ellipsoid by its largest axis


def _mesh_files(spec: mujoco.MjSpec, model_path: str) -> dict[str, tuple[str, np.ndarray]]:
    root = spec.modelfiledir or os.path.dirname(model_path)
    out = {}
    for mesh in spec.meshes:
        path = os.path.normpath(os.path.join(root, spec.meshdir, mesh.file))
        if not os.path.isfile(path):
            raise FileNotFoundError(f"mesh {mesh.name!r}: file {path} not found")
        out[mesh.name] = (path, np.array(mesh.scale))
    return out


def robot_urdf(rm: RobotModel) -> str:
    """A URDF of the robot as the simulator builds it (locked joints welded, see top_core.model);
    ``rm`` is a model of :meth:`RobotModel.build` (its mesh files are found in the robot's MJCF)."""
    robot, model = rm.robot, rm.model
    mesh_files = _mesh_files(build_spec(robot), robot.model_path())
    drawn: dict[int, list[int]] = {}
    for g in _drawn_geoms(model):
        drawn.setdefault(int(model.geom_bodyid[g]), []).append(g)
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(robot.name)}>"]
    for b in range(1, model.nbody):
        lines.append(f"  <link name={quoteattr(model.body(b).name)}>")
        for i, g in enumerate(drawn.get(b, [])):
            geometry, pos, quat = _geometry(model, g, mesh_files)
            r = _rgba(model, g)
            lines += [
                "    <visual>",
                f"      {_origin(pos, quat)}",
                f"      <geometry>{geometry}</geometry>",
                f'      <material name="{model.body(b).name}_{i}"><color rgba="{r[0]:.4g} {r[1]:.4g} '
                f'{r[2]:.4g} {r[3]:.4g}"/></material>',
                "    </visual>",
            ]
        lines.append("  </link>")
    for b in range(1, model.nbody):
        parent = int(model.body_parentid[b])
        if parent == 0:
            continue  # the base: its pose in the world comes from the transforms
        joints = [int(model.body_jntadr[b]) + k for k in range(int(model.body_jntnum[b]))]
        name, kind, extra = f"{model.body(b).name}_weld", "fixed", ""
        if joints:
            j = joints[0]
            if len(joints) > 1 or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE or np.any(model.jnt_pos[j] != 0):
                raise ConfigError(
                    f"body {model.body(b).name!r}: only one hinge at the body origin per body "
                    f"translates to URDF, got {len(joints)} joint(s) of type {int(model.jnt_type[j])}"
                )
            name, kind = model.joint(j).name, "revolute"
            try:
                spec_j = robot.joints[robot.joint_index(name)]
            except UnknownNameError:
                raise ConfigError(
                    f"joint {name!r} of the model is not a controlled joint of robot {robot.name}; "
                    f"controlled: {list(robot.joint_names)}"
                ) from None
            ax = model.jnt_axis[j]
            extra = (
                f'\n    <axis xyz="{ax[0]:.9g} {ax[1]:.9g} {ax[2]:.9g}"/>'
                f'\n    <limit lower="{spec_j.lower:.9g}" upper="{spec_j.upper:.9g}" '
                f'effort="{spec_j.torque_limit:.9g}" velocity="{spec_j.velocity_limit:.9g}"/>'
            )
        lines += [
            f'  <joint name={quoteattr(name)} type="{kind}">',
            f"    <parent link={quoteattr(model.body(parent).name)}/>",
            f"    <child link={quoteattr(model.body(b).name)}/>",
            f"    {_origin(model.body_pos[b], model.body_quat[b])}{extra}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
