"""Where every link of the robot is: the transform tree of the links from joint positions and a
base pose, the hands of a reference pose, and the pairing of joint states with base poses.

What a viewer (Foxglove live, a recorded bag's /tf) needs from what a robot publishes:
``/joint_states`` plus a base pose, from ``/sim/ground_truth`` when a simulator publishes it,
else the IMU's orientation with the feet on the floor (a real robot), else upright on its feet.

Frames are the model's body names; the root is the model's world body (``world``, the frame of
/sim/ground_truth). Positions in m, quaternions (w, x, y, z) as MuJoCo writes them.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from top_core.errors import ConfigError, InvalidInputError
from top_core.model import RobotModel
from top_core.robots.description import RobotDescription

BASE_SOURCES = ("ground_truth", "imu", "default")
IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])
IDENTITY_QUAT.setflags(write=False)


@dataclass(frozen=True)
class Transform:
    """The pose of frame ``child`` in frame ``parent``: translation (3,) m and rotation (4,) w, x, y, z."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class BasePose:
    """The base body's pose in the world frame and where it came from (one of BASE_SOURCES)."""

    position: np.ndarray  # (3,) m
    orientation: np.ndarray  # (4,) w, x, y, z, unit
    source: str


@dataclass(frozen=True)
class RobotState:
    """One joint state (control order, rad) with the base pose of its stamp."""

    stamp_ns: int
    q: np.ndarray
    base: BasePose


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) w, x, y, z quaternions."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def unit_quat(name: str, q: Sequence[float] | np.ndarray) -> np.ndarray:
    """(4,) w, x, y, z normalised; InvalidInputError naming ``name`` when not finite or near zero."""
    a = np.asarray(q, dtype=np.float64)
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be 4 finite values (w, x, y, z), got {a.tolist()}")
    n = float(np.linalg.norm(a))
    if not n > 1e-6:
        raise InvalidInputError(f"{name} has norm {n:.3g}: not a rotation")
    return a / n


class LinkFrames:
    """Forward kinematics of every body of a free-base robot model.

    frames = LinkFrames.for_robot(get_robot())
    q = frames.joint_positions(msg.name, msg.position)      # unnamed joints at the default pose
    tree = frames.transforms(q, frames.standing_base(q))     # world -> base -> ... -> each link
    """

    def __init__(self, rm: RobotModel):
        if not rm.free_base:
            raise ConfigError(f"robot {rm.robot.name}: LinkFrames needs a model with a free base joint")
        self.rm = rm
        self.robot: RobotDescription = rm.robot
        model = rm.model
        self._data = mujoco.MjData(model)
        self._scratch = mujoco.MjData(model)
        self.world = model.body(0).name
        self.links: tuple[str, ...] = tuple(model.body(b).name for b in range(1, model.nbody))
        self.parents: tuple[str, ...] = tuple(
            model.body(int(model.body_parentid[b])).name for b in range(1, model.nbody)
        )
        self.base = self.robot.base_body
        self._parent_ids = np.array(model.body_parentid[1:])
        self._index = {n: i for i, n in enumerate(self.robot.joint_names)}

    @classmethod
    def for_robot(cls, robot: RobotDescription) -> LinkFrames:
        return cls(RobotModel.build(robot))

    # ----- inputs
    def joint_positions(self, names: Sequence[str], values: Sequence[float]) -> np.ndarray:
        """(n,) control-order positions: the named joints from ``values``, the others at the
        robot's default pose. InvalidInputError for unknown or repeated names, a length mismatch
        or a non-finite value."""
        names = list(names)
        a = np.asarray(values, dtype=np.float64)
        if a.shape != (len(names),):
            raise InvalidInputError(f"{a.size} positions for {len(names)} joint names")
        unknown = [n for n in names if n not in self._index]
        if unknown:
            raise InvalidInputError(
                f"unknown joint name(s) {unknown}; expected names from {list(self.robot.joint_names)}"
            )
        if len(set(names)) != len(names):
            raise InvalidInputError(f"duplicate joint names in {names}")
        if not np.all(np.isfinite(a)):
            raise InvalidInputError("joint positions contain NaN or infinite values")
        q = np.array(self.robot.default_positions)
        q[[self._index[n] for n in names]] = a
        return q

    # ----- kinematics
    def _kinematics(self, data: mujoco.MjData, q: np.ndarray, position, orientation) -> None:
        data.qpos[:] = self.rm.model.qpos0
        data.qpos[0:3] = position
        data.qpos[3:7] = orientation
        data.qpos[self.rm.qpos_idx] = q
        mujoco.mj_kinematics(self.rm.model, data)

    def transforms(self, q: np.ndarray, base: BasePose) -> list[Transform]:
        """Every link in its parent link's frame (the base in the world frame), in body order:
        a parent always comes before its children."""
        d = self._data
        self._kinematics(d, q, base.position, base.orientation)
        pos, quat, mat = d.xpos[1:], d.xquat[1:], d.xmat.reshape(-1, 3, 3)
        ppos, pquat, pmat = d.xpos[self._parent_ids], d.xquat[self._parent_ids], mat[self._parent_ids]
        trans = np.einsum("kji,kj->ki", pmat, pos - ppos)  # R_parent^T (x_child - x_parent)
        rot = quat_mul(quat_conj(pquat), quat)
        rot /= np.linalg.norm(rot, axis=1, keepdims=True)
        return [
            Transform(p, c, trans[k].copy(), rot[k].copy())
            for k, (p, c) in enumerate(zip(self.parents, self.links, strict=True))
        ]

    def world_poses(self, q: np.ndarray, base: BasePose) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """{link: (position, quaternion)} in the world frame."""
        d = self._data
        self._kinematics(d, q, base.position, base.orientation)
        return {n: (d.xpos[k + 1].copy(), d.xquat[k + 1].copy()) for k, n in enumerate(self.links)}

    def hand_positions(self, q: np.ndarray) -> np.ndarray:
        """(2, 3) left and right hand sites (palm centres) in the base frame, for pose ``q``."""
        d = self._scratch
        self._kinematics(d, q, np.zeros(3), IDENTITY_QUAT)
        return d.site_xpos[self.rm.hand_sites].copy()

    def standing_base(
        self, q: np.ndarray, orientation: Sequence[float] | np.ndarray = IDENTITY_QUAT, source: str = "default"
    ) -> BasePose:
        """The base over the origin with ``orientation``, at the height that puts the lowest
        point of the feet on the floor (z = 0): what a robot without a position estimate shows."""
        quat = unit_quat("base orientation", orientation)
        d = self._scratch
        self._kinematics(d, q, np.zeros(3), quat)
        return BasePose(np.array([0.0, 0.0, -self.rm.lowest_foot_point(d)]), quat, source)


class BaseSync:
    """Pairs each joint state with the base pose of the same stamp.

    Base sources, preferred in this order while they are fresh (within ``max_age`` s of the joint
    state's stamp): ground truth, the IMU's orientation (feet on the floor), upright on the feet.
    A simulator publishes a tick's joint state before its base pose, so a joint state waits for
    the base pose of its stamp, or for the next joint state (then the newest base pose serves).
    Every call returns the states it completed, oldest first.
    """

    def __init__(self, frames: LinkFrames, max_age: float = 0.5, history: int = 16):
        if not (0.0 < max_age < 1e6):
            raise ConfigError(f"max_age={max_age!r} s must be in (0, 1e6)")
        self.frames = frames
        self.max_age_ns = int(max_age * 1e9)
        self._gt: deque[tuple[int, np.ndarray, np.ndarray]] = deque(maxlen=history)
        self._imu: deque[tuple[int, np.ndarray]] = deque(maxlen=history)
        self._pending: tuple[int, np.ndarray] | None = None

    def _fresh(self, samples: deque, stamp_ns: int) -> bool:
        return bool(samples) and abs(samples[-1][0] - stamp_ns) <= self.max_age_ns

    def source_for(self, stamp_ns: int) -> str:
        """The base source a joint state of ``stamp_ns`` is paired with."""
        if self._fresh(self._gt, stamp_ns):
            return "ground_truth"
        if self._fresh(self._imu, stamp_ns):
            return "imu"
        return "default"

    def _base(self, stamp_ns: int, q: np.ndarray, exact: bool) -> BasePose | None:
        source = self.source_for(stamp_ns)
        if source == "ground_truth":
            poses = [g for g in self._gt if g[0] == stamp_ns]
            if not poses and exact:
                return None
            _, pos, quat = poses[-1] if poses else self._gt[-1]
            return BasePose(pos, quat, source)
        if source == "imu":
            imus = [i for i in self._imu if i[0] == stamp_ns]
            if not imus and exact:
                return None
            return self.frames.standing_base(q, (imus[-1] if imus else self._imu[-1])[1], "imu")
        return self.frames.standing_base(q)

    def _resolve_pending(self, exact: bool) -> list[RobotState]:
        if self._pending is None:
            return []
        stamp, q = self._pending
        base = self._base(stamp, q, exact)
        if base is None:
            return []
        self._pending = None
        return [RobotState(stamp, q, base)]

    def joint_state(self, stamp_ns: int, q: np.ndarray) -> list[RobotState]:
        out = self._resolve_pending(exact=False)
        self._pending = (int(stamp_ns), np.asarray(q, dtype=np.float64))
        return out + self._resolve_pending(exact=True)

    def ground_truth(
        self, stamp_ns: int, position: Sequence[float] | np.ndarray, orientation: Sequence[float] | np.ndarray
    ) -> list[RobotState]:
        pos = np.asarray(position, dtype=np.float64)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise InvalidInputError(f"ground truth position must be 3 finite values, got {pos.tolist()}")
        self._gt.append((int(stamp_ns), pos, unit_quat("ground truth orientation", orientation)))
        return self._resolve_pending(exact=True)

    def imu(self, stamp_ns: int, orientation: Sequence[float] | np.ndarray) -> list[RobotState]:
        self._imu.append((int(stamp_ns), unit_quat("IMU orientation", orientation)))
        return self._resolve_pending(exact=True)

    def flush(self) -> list[RobotState]:
        """The waiting joint state, with the newest base pose (at the end of a recording)."""
        return self._resolve_pending(exact=False)
