"""Frame layout m_t and motion windows M_t of the motion prior (numpy only).

A frame m_t is one row of ``FrameLayout.dim`` = 9 + 2 J values (39 for the G1, J = 15):

    [0:3]    r_t      root position, m, world frame
    [3:9]    theta_t  base orientation, 6D (first two columns of R, column-major)
    [9:9+J]  q        upper-body joint positions, rad, ``robot.upper_joint_names`` order
    [9+J:]   dq       upper-body joint velocities, rad/s, same order

A window M_t holds the 2W+1 frames m_(t-W) .. m_(t+W) sampled at the control period around
the centre frame t. Source clips are 0.01 s apart, the control period is 0.02 s, so a
window takes every ``stride`` = 2nd source frame. Frames beyond a clip's ends repeat the
edge frame.

The decoder reconstructs ``FrameLayout.out_dim`` = 6 + 2 J values per frame
(orientation, q, dq): the root is held constant during standing manipulation, so it is an
input only.

NOTE: the encoder sees the root *relative to the window centre* (r_(t+k) - r_t, done inside
the model and the exported graph). A held-constant root is then exactly 0 whatever constant
a source publishes (a bag player at the default pelvis height, a teleop source at the
origin), so a different root convention cannot shift the latent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from top_core.config import whole_ratio
from top_core.errors import ConfigError, InvalidInputError
from top_core.retiming import FRAME_PERIOD
from top_core.rotations import IDENTITY_6D

SOURCE_PERIOD = FRAME_PERIOD  # s between dataset frames (100 Hz)
CONTROL_PERIOD = 0.02  # s between window frames (the 50 Hz control loop)


@dataclass(frozen=True)
class FrameLayout:
    """Index layout of a frame for ``num_joints`` upper-body joints."""

    num_joints: int

    @property
    def dim(self) -> int:
        return 9 + 2 * self.num_joints

    @property
    def out_dim(self) -> int:
        return 6 + 2 * self.num_joints

    # input frame
    @property
    def root(self) -> slice:
        return slice(0, 3)

    @property
    def orientation(self) -> slice:
        return slice(3, 9)

    @property
    def q(self) -> slice:
        return slice(9, 9 + self.num_joints)

    @property
    def dq(self) -> slice:
        return slice(9 + self.num_joints, 9 + 2 * self.num_joints)

    # decoder output frame
    @property
    def out_orientation(self) -> slice:
        return slice(0, 6)

    @property
    def out_q(self) -> slice:
        return slice(6, 6 + self.num_joints)

    @property
    def out_dq(self) -> slice:
        return slice(6 + self.num_joints, 6 + 2 * self.num_joints)

    def describe(self) -> list[str]:
        """Names of the input features, for metadata."""
        j = self.num_joints
        return (
            ["root_x", "root_y", "root_z"]
            + [f"theta6d_{i}" for i in range(6)]
            + [f"q_{i}" for i in range(j)]
            + [f"dq_{i}" for i in range(j)]
        )


def window_stride(control_period: float = CONTROL_PERIOD, source_period: float = SOURCE_PERIOD) -> int:
    """Source frames per window step; the ratio must be a whole number."""
    if not (control_period > 0 and source_period > 0):
        raise ConfigError(f"control_period={control_period} and source_period={source_period} must be > 0")
    stride = whole_ratio(control_period, source_period)
    if stride is None:
        raise ConfigError(
            f"control_period={control_period} s is not a whole number of source periods ({source_period} s)"
        )
    return stride


def build_frames(
    q: np.ndarray, dq: np.ndarray, root: np.ndarray | None = None, orientation_6d: np.ndarray | None = None
) -> np.ndarray:
    """(T, J) positions and velocities (+ optional (T, 3)/(3,) root, (T, 6)/(6,) 6D) -> (T, 9 + 2J) frames.

    Missing root/orientation mean a standing robot: root 0 (only relative root matters) and
    the identity orientation.
    """
    q = np.asarray(q, dtype=np.float64)
    dq = np.asarray(dq, dtype=np.float64)
    if q.ndim != 2 or dq.shape != q.shape:
        raise InvalidInputError(f"q has shape {q.shape} and dq {dq.shape}; expected two equal (T, J) arrays")
    t = q.shape[0]
    r = np.zeros((t, 3)) if root is None else np.broadcast_to(np.asarray(root, dtype=np.float64), (t, 3))
    o = IDENTITY_6D if orientation_6d is None else np.asarray(orientation_6d, dtype=np.float64)
    o = np.broadcast_to(o, (t, 6))
    return np.concatenate([r, o, q, dq], axis=1)


def window_indices(n_frames: int, centers: np.ndarray, window_half: int, stride: int) -> np.ndarray:
    """(N,) centre indices -> (N, 2W+1) source indices into a clip of ``n_frames``, edge-padded."""
    if n_frames < 1:
        raise InvalidInputError("a clip needs at least one frame")
    offsets = np.arange(-window_half, window_half + 1) * stride
    idx = np.asarray(centers, dtype=np.int64)[:, None] + offsets[None, :]
    return np.clip(idx, 0, n_frames - 1)


def clip_windows(frames: np.ndarray, window_half: int, stride: int, centers: np.ndarray | None = None) -> np.ndarray:
    """Windows (N, 2W+1, D) of one clip's (T, D) frames around ``centers`` (default: every frame)."""
    frames = np.asarray(frames)
    if centers is None:
        centers = np.arange(frames.shape[0])
    return frames[window_indices(frames.shape[0], centers, window_half, stride)]
