"""Rotation helpers. Conventions: MuJoCo quaternions are (w, x, y, z); pinocchio and
ROS geometry_msgs use (x, y, z, w). Functions say which they take.

The 6D rotation representation is the first two columns of the rotation matrix
(Zhou et al. 2019), flattened column-major: (c0x, c0y, c0z, c1x, c1y, c1z).
"""

from __future__ import annotations

import numpy as np

IDENTITY_6D = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
IDENTITY_6D.setflags(write=False)


def quat_wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion w,x,y,z -> (3, 3) rotation matrix."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def matrix_to_6d(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 6): first two columns, column-major."""
    r = np.asarray(r)
    return np.concatenate([r[..., :, 0], r[..., :, 1]], axis=-1)


def sixd_to_matrix(d6: np.ndarray) -> np.ndarray:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt on the two columns.

    NOTE: a degenerate input (parallel or zero columns) yields NaN; callers validate first.
    """
    d6 = np.asarray(d6, dtype=np.float64)
    a1, a2 = d6[..., 0:3], d6[..., 3:6]
    b1 = a1 / np.linalg.norm(a1, axis=-1, keepdims=True)
    a2p = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = a2p / np.linalg.norm(a2p, axis=-1, keepdims=True)
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-1)


def projected_gravity(quat_wxyz: np.ndarray) -> np.ndarray:
    """Gravity direction (unit, pointing down) expressed in the base frame: R^T [0, 0, -1].

    Upright: (0, 0, -1). The paper's E_g uses its x-y part: the tilt of the base.
    """
    r = quat_wxyz_to_matrix(quat_wxyz)
    return r.T @ np.array([0.0, 0.0, -1.0])


def tilt_angle(quat_wxyz: np.ndarray) -> float:
    """Angle (rad) between the base z axis and the world z axis."""
    r = quat_wxyz_to_matrix(quat_wxyz)
    return float(np.arccos(np.clip(r[2, 2], -1.0, 1.0)))
