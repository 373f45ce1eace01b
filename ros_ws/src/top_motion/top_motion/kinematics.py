"""Fixed-base upper-body kinematics of the robot: hand positions, damped-least-squares IK and
self-collision checks, on the MuJoCo model from ``top_core.model`` (no rclpy).

The base stands in the default pose with the legs at their default angles; only the upper
joints (waist yaw and both arms, ``robot.upper_joint_names`` order) move. Units: m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from top_core.errors import InvalidInputError, UnknownNameError
from top_core.model import RobotModel
from top_core.robots import RobotDescription, get_robot

SIDES = ("left", "right")
# Roles of a 7-DoF humanoid arm, in chain order from the shoulder (G1, H1-2, ...).
ARM_ROLES = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw")


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray  # (15,) upper-joint angles, rad
    error: float  # m, largest remaining hand position error
    iterations: int

    @property
    def converged(self) -> bool:
        return self.error <= 2e-3


class UpperBodyKinematics:
    """Kinematics of the upper body on a private copy of the MuJoCo model.

    ``collision_margin``: robot geoms closer than this (m) count as colliding, so that a clip
    that passes the check keeps a small clearance between links.
    """

    def __init__(
        self, robot: RobotDescription | None = None, *, collision_margin: float = 0.01, limit_margin: float = 0.05
    ):
        if not (0.0 <= collision_margin <= 0.1):
            raise InvalidInputError(f"collision_margin={collision_margin} m is outside [0, 0.1]")
        if not (0.0 <= limit_margin <= 0.3):
            raise InvalidInputError(f"limit_margin={limit_margin} rad is outside [0, 0.3]")
        self.robot = robot or get_robot()
        rm = RobotModel.build(self.robot)
        self.robot_model = rm
        self.model = rm.model
        self.data = mujoco.MjData(self.model)
        self.qpos0 = rm.default_qpos()
        upper = self.robot.upper_indices
        self.joint_names: tuple[str, ...] = self.robot.upper_joint_names
        self.qpos_adr = rm.qpos_idx[upper]
        self.dof_adr = rm.dof_idx[upper]
        self.lower = np.asarray(self.robot.lower_limits[upper], dtype=np.float64)
        self.upper = np.asarray(self.robot.upper_limits[upper], dtype=np.float64)
        self.velocity_limits = np.asarray(self.robot.velocity_limits[upper], dtype=np.float64)
        self.rest = np.asarray(self.robot.default_positions[upper], dtype=np.float64)
        self.limit_margin = float(limit_margin)
        self.safe_lower = self.lower + limit_margin
        self.safe_upper = self.upper - limit_margin
        self.hand_sites = rm.hand_sites
        self.collision_margin = float(collision_margin)

        # Joint groups, derived from the kinematic tree (never from a list of names):
        # an arm is every upper joint below the shoulder body; its positioning joints are those
        # on bodies up to the elbow, the wrist joints the rest.
        m = self.model
        jbody = [int(m.jnt_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]) for n in self.joint_names]
        self.arm: dict[str, np.ndarray] = {}
        self.arm_position: dict[str, np.ndarray] = {}
        self.wrist: dict[str, np.ndarray] = {}
        for side, shoulder, elbow in zip(SIDES, self.robot.shoulder_bodies, self.robot.elbow_bodies, strict=True):
            sb, eb = self._body(shoulder), self._body(elbow)
            arm = [i for i, b in enumerate(jbody) if self._is_descendant(b, sb)]
            pos = [i for i in arm if self._is_descendant(eb, jbody[i])]
            self.arm[side] = np.array(arm)
            self.arm_position[side] = np.array(pos)
            self.wrist[side] = np.array([i for i in arm if i not in pos])
        for side in SIDES:
            if len(self.arm[side]) != len(ARM_ROLES) or len(self.arm_position[side]) != 4:
                raise InvalidInputError(
                    f"{side} arm has joints {[self.joint_names[i] for i in self.arm[side]]}; the motion generator "
                    f"expects a 7-DoF arm with roles {list(ARM_ROLES)}"
                )
        # role -> index into the 15 upper joints, per side, roles in chain order (body depth)
        self.role: dict[str, dict[str, int]] = {
            s: {
                r: int(i)
                for r, i in zip(
                    ARM_ROLES, sorted(self.arm[s].tolist(), key=lambda i: self._depth(jbody[i])), strict=True
                )
            }
            for s in SIDES
        }
        in_arm = set(np.concatenate(list(self.arm.values())).tolist())
        self.torso_joints = np.array([i for i in range(len(self.joint_names)) if i not in in_arm])

        # Self-collision set-up: the moving bodies are those below the first upper joint's body.
        root = min(jbody, key=lambda b: self._depth(b))
        self._moving_bodies = frozenset(b for b in range(m.nbody) if self._is_descendant(b, root))
        self._robot_geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] != 0])
        m.geom_margin[self._robot_geoms] = self.collision_margin
        self._jacp = np.zeros((3, m.nv))
        # NOTE: a few links of one chain sit closer than any useful margin by construction (the
        # elbow and the wrist pitch link, across the short wrist roll link). Pairs of one chain
        # (one body an ancestor of the other) that touch in the rest pose are ignored; any other
        # pair touching at rest means the model or the margin is wrong.
        self._ignored: frozenset[tuple[int, int]] = frozenset()
        at_rest = self._colliding_bodies(self.rest)
        structural = {p for p in at_rest if self._is_descendant(p[0], p[1]) or self._is_descendant(p[1], p[0])}
        if at_rest - structural:
            names = sorted((m.body(a).name, m.body(b).name) for a, b in at_rest - structural)
            raise InvalidInputError(f"rest pose already in self-collision at margin {collision_margin} m: {names}")
        self._ignored = frozenset(structural)

    # ------------------------------------------------------------ tree helpers
    def _body(self, name: str) -> int:
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i < 0:
            raise UnknownNameError("body", name, [self.model.body(k).name for k in range(self.model.nbody)])
        return i

    def _depth(self, b: int) -> int:
        d = 0
        while b != 0:
            b = int(self.model.body_parentid[b])
            d += 1
        return d

    def _is_descendant(self, b: int, ancestor: int) -> bool:
        while True:
            if b == ancestor:
                return True
            if b == 0:
                return False
            b = int(self.model.body_parentid[b])

    # ------------------------------------------------------------ forward kinematics
    def _set(self, q: np.ndarray) -> None:
        d = self.data
        d.qpos[:] = self.qpos0
        d.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, d)

    def hand_positions(self, q: np.ndarray) -> np.ndarray:
        """(2, 3) world positions (m) of the left and right hand sites at upper pose ``q``."""
        self._set(np.asarray(q, dtype=np.float64))
        return self.data.site_xpos[self.hand_sites].copy()

    def shoulder_positions(self) -> np.ndarray:
        """(2, 3) shoulder positions (m) in the rest pose: the centre of each arm's workspace."""
        self._set(self.rest)
        return np.array([self.data.xpos[self._body(b)] for b in self.robot.shoulder_bodies])

    def within_limits(self, q: np.ndarray) -> bool:
        """All angles finite and inside the limits shrunk by ``limit_margin`` (NaN fails)."""
        q = np.asarray(q)
        return bool(np.all((self.safe_lower - 1e-9 <= q) & (q <= self.safe_upper + 1e-9)))

    def clip(self, q: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(q, self.safe_lower), self.safe_upper)

    # ------------------------------------------------------------ inverse kinematics
    def solve(
        self,
        q_init: np.ndarray,
        targets: dict[str, np.ndarray],
        *,
        posture: np.ndarray | None = None,
        iterations: int = 60,
        tol: float = 1e-3,
        damping: float = 0.03,
        posture_gain: float = 0.05,
    ) -> IKResult:
        """Hand position IK by damped least squares with a posture bias in the null space.

        targets: side ("left"/"right") -> (3,) world position of that hand site (m).
        Only the positioning joints of the targeted arms move (shoulder and elbow); the waist and
        the wrists keep their ``q_init`` values, so callers set them explicitly. Joint limits
        (shrunk by the margin) are enforced by clipping every step.
        """
        for side in targets:
            if side not in SIDES:
                raise UnknownNameError("hand", side, SIDES)
        q = self.clip(np.array(q_init, dtype=np.float64))
        posture = self.rest if posture is None else np.asarray(posture, dtype=np.float64)
        active = np.concatenate([self.arm_position[s] for s in targets])
        sites = [int(self.hand_sites[SIDES.index(s)]) for s in targets]
        goal = np.concatenate([np.asarray(targets[s], dtype=np.float64) for s in targets])
        cols = self.dof_adr[active]
        lo, hi = self.safe_lower[active], self.safe_upper[active]
        damp = (damping**2) * np.eye(3 * len(sites))
        jac = np.empty((3 * len(sites), len(active)))
        qa = q[active]
        m, d = self.model, self.data
        err_norm = np.inf
        it = 0
        # NOTE: written for speed (this loop is most of the generator's time): no temporaries
        # beyond the small Jacobian, no identity matrices, one kinematics pass per iteration.
        while it < iterations:
            it += 1
            d.qpos[:] = self.qpos0
            d.qpos[self.qpos_adr] = q
            mujoco.mj_kinematics(m, d)
            e = goal - d.site_xpos[sites].reshape(-1)
            err_norm = float(np.sqrt((e.reshape(-1, 3) ** 2).sum(axis=1).max()))
            if err_norm <= tol:
                break
            mujoco.mj_comPos(m, d)
            for k, site in enumerate(sites):
                mujoco.mj_jacSite(m, d, self._jacp, None, site)
                jac[3 * k : 3 * k + 3] = self._jacp[:, cols]
            w = np.linalg.solve(jac @ jac.T + damp, jac)  # (J J^T + l^2)^-1 J
            v = posture_gain * (posture[active] - qa)  # posture bias
            dq = w.T @ e + v - w.T @ (jac @ v)  # J+ e + (I - J+ J) v
            step = np.abs(dq).max()
            if step > 0.2:
                dq *= 0.2 / step
            qa = np.minimum(np.maximum(qa + dq, lo), hi)
            q[active] = qa
        return IKResult(q=q, error=err_norm, iterations=it)

    # ------------------------------------------------------------ self-collision
    def collisions(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Pairs of robot bodies closer than ``collision_margin`` at upper pose ``q``.

        Only pairs with at least one moving (upper-body) body count; floor contacts never do.
        MuJoCo already drops parent-child pairs.
        """
        m = self.model
        return [(m.body(a).name, m.body(b).name) for a, b in sorted(self._colliding_bodies(q))]

    def _colliding_bodies(self, q: np.ndarray) -> set[tuple[int, int]]:
        self._set(np.asarray(q, dtype=np.float64))
        mujoco.mj_collision(self.model, self.data)
        out = set()
        m, d = self.model, self.data
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            if b1 == 0 or b2 == 0:
                continue
            if b1 not in self._moving_bodies and b2 not in self._moving_bodies:
                continue
            pair = (min(b1, b2), max(b1, b2))
            if pair in self._ignored:
                continue
            if c.dist < self.collision_margin:
                out.add(pair)
        return out

    def first_collision(self, frames: np.ndarray, stride: int = 1) -> tuple[int, list[tuple[str, str]]] | None:
        """(frame index, colliding pairs) of the first colliding frame of (T, 15) ``frames``, or None."""
        n = len(frames)
        idx = list(range(0, n, stride))
        if idx[-1] != n - 1:
            idx.append(n - 1)
        for k in idx:
            pairs = self.collisions(frames[k])
            if pairs:
                return k, pairs
        return None


def reach(
    kin: UpperBodyKinematics, targets: dict[str, np.ndarray], starts: list[np.ndarray], **solve_kwargs
) -> IKResult | None:
    """First converged, collision-free IK solution over the start postures, tried in order.

    Each start is also the posture bias of its solve, so different starts give different
    elbow placements; None when no start works (caller samples another target).
    """
    for q0 in starts:
        res = kin.solve(q0, targets, posture=q0, **solve_kwargs)
        if res.converged and not kin.collisions(res.q):
            return res
    return None
