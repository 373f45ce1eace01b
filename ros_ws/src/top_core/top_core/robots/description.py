"""The robot-agnostic shape of a humanoid description used across the stack."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from top_core.errors import ConfigError, UnknownNameError

LEG_GAINS = ("policy", "hold")  # the legs' PD gains: the policy gains (kp/kd) or the hold gains


@dataclass(frozen=True)
class JointSpec:
    """One controlled joint.

    Units: rad, rad/s, N m, N m/rad, N m s/rad.
    ``kp``/``kd`` are the gains the controllers use by default; ``hold_kp``/``hold_kd`` are
    the stiffer gains of the simulator's built-in hold controller.
    """

    name: str
    group: str  # "leg" | "upper"
    default_position: float
    lower: float
    upper: float
    velocity_limit: float
    torque_limit: float
    kp: float
    kd: float
    hold_kp: float
    hold_kd: float


@dataclass(frozen=True)
class RobotDescription:
    """Everything the stack knows about one humanoid.

    Joint order: ``joints`` is the control order used on every array that crosses a
    process boundary (legs first, then upper body). Messages still carry names.

    Mirroring: ``mirror`` maps every joint to ``(image, sign)``, the joint that mirrors it across
    the sagittal plane (itself for a joint on that plane) and the factor between their angles:
    the mirror image of pose q has ``q[image] = sign * q[joint]``. The map is symmetric.
    """

    name: str
    model_path: Callable[[], str]  # returns the MJCF scene path (model not copied into the repo)
    joints: tuple[JointSpec, ...]
    locked_joints: tuple[str, ...]  # removed from the model: bodies welded at 0
    base_body: str
    torso_body: str
    imu_site: str
    foot_bodies: tuple[str, str]  # left, right
    hand_bodies: tuple[str, str]  # left, right (bodies the hand sites attach to)
    hand_site_offset: tuple[float, float, float]  # m, hand site in the hand body frame
    shoulder_bodies: tuple[str, str]
    elbow_bodies: tuple[str, str]
    default_base_height: float  # m, pelvis height in the default stance
    fall_min_base_height: float  # m, below this the robot has fallen
    fall_max_tilt: float  # rad, base tilt (from upright) above this is a fall
    mirror: Mapping[str, tuple[str, float]]  # joint -> (mirror-image joint, sign), see above
    plot_joints: tuple[str, ...]  # upper joints a figure shows when it cannot show all of them
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = self.joint_names
        if set(self.mirror) != set(names):
            raise ConfigError(
                f"robot {self.name}: mirror map must cover exactly the joints; missing "
                f"{[n for n in names if n not in self.mirror]}, unknown "
                f"{[n for n in self.mirror if n not in names]}"
            )
        for joint, (image, sign) in self.mirror.items():
            if image not in self.mirror:
                raise UnknownNameError(f"mirror image of joint {joint!r}", image, names)
            if sign not in (1.0, -1.0) or self.mirror[image] != (joint, sign):
                raise ConfigError(
                    f"robot {self.name}: mirror of {joint!r} is {(image, sign)}, of {image!r} "
                    f"{self.mirror[image]}; need a sign of +-1 and a symmetric map"
                )
        for joint in self.plot_joints:
            if joint not in self.upper_joint_names:
                raise UnknownNameError("plot joint (an upper joint)", joint, self.upper_joint_names)

    # ----- derived views (never written out by hand elsewhere) -----
    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @cached_property
    def leg_joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints if j.group == "leg")

    @cached_property
    def upper_joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints if j.group == "upper")

    @cached_property
    def leg_indices(self) -> np.ndarray:
        return np.array([i for i, j in enumerate(self.joints) if j.group == "leg"])

    @cached_property
    def upper_indices(self) -> np.ndarray:
        return np.array([i for i, j in enumerate(self.joints) if j.group == "upper"])

    @cached_property
    def num_joints(self) -> int:
        return len(self.joints)

    def _arr(self, attr: str) -> np.ndarray:
        a = np.array([getattr(j, attr) for j in self.joints], dtype=np.float64)
        a.setflags(write=False)
        return a

    @cached_property
    def default_positions(self) -> np.ndarray:
        return self._arr("default_position")

    @cached_property
    def lower_limits(self) -> np.ndarray:
        return self._arr("lower")

    @cached_property
    def upper_limits(self) -> np.ndarray:
        return self._arr("upper")

    @cached_property
    def velocity_limits(self) -> np.ndarray:
        return self._arr("velocity_limit")

    @cached_property
    def torque_limits(self) -> np.ndarray:
        return self._arr("torque_limit")

    @cached_property
    def kp(self) -> np.ndarray:
        return self._arr("kp")

    @cached_property
    def kd(self) -> np.ndarray:
        return self._arr("kd")

    @cached_property
    def hold_kp(self) -> np.ndarray:
        return self._arr("hold_kp")

    @cached_property
    def hold_kd(self) -> np.ndarray:
        return self._arr("hold_kd")

    def gains(self, leg_gains: str = "policy") -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd) of every joint in control order: the default gains, with the legs' replaced by
        the stiff hold gains when ``leg_gains`` is "hold"."""
        if leg_gains not in LEG_GAINS:
            raise UnknownNameError("leg_gains", leg_gains, LEG_GAINS)
        kp, kd = self.kp.copy(), self.kd.copy()
        if leg_gains == "hold":
            leg = self.leg_indices
            kp[leg], kd[leg] = self.hold_kp[leg], self.hold_kd[leg]
        return kp, kd

    @cached_property
    def _index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.joint_names)}

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in control order; lists valid names when unknown."""
        try:
            return self._index[name]
        except KeyError:
            raise UnknownNameError("joint", name, self.joint_names) from None

    def indices_of(self, names: Sequence[str]) -> np.ndarray:
        return np.array([self.joint_index(n) for n in names], dtype=np.int64)

    def mirror_of(self, name: str) -> tuple[str, float]:
        """(image, sign) of joint ``name`` under left/right mirroring (see the class docstring)."""
        try:
            return self.mirror[name]
        except KeyError:
            raise UnknownNameError("joint", name, self.joint_names) from None
