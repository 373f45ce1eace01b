"""Centroidal quantities of the robot from its kinematic model alone (pinocchio), no simulator state.

This is what a model-based re-timer needs on a real robot: given an upper-body reference
(positions, velocities, accelerations) and the legs at the standing pose, where is the
whole-body CoM and where would the ZMP be if the reference were executed?

The model is the simulator's own (``top_core.model.build_spec``: the same locked joints and
payload), parsed by pinocchio from its MJCF, with the free base at the standing pose and at
rest. Pinocchio's free-flyer quaternion is x, y, z, w (MuJoCo's is w, x, y, z); the base stays
upright here, so only the identity is ever written.

ZMP on flat ground (z = the soles' height), from Newton-Euler about the CoM c with the rate of
centroidal angular momentum L' (the horizontal moment of the contact forces vanishes at the ZMP):

    p_x = c_x - (h c''_x + L'_y / m) / (g + c''_z)
    p_y = c_y - (h c''_y - L'_x / m) / (g + c''_z),      h = c_z - z_sole

For a reference played at a constant rate r (source seconds per second: r = 0.01 / dt), the
joint velocity scales with r and the acceleration with r^2, and so do c'' and L' (both are
A(q) a + A'(q, v) v). Linearised in the (small) vertical acceleration, the ZMP is therefore
``p(r) = c_xy + r^2 D`` with the offset D computed once at the original speed.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from top_core.robots.description import RobotDescription
from top_core.stability import convex_hull_2d, signed_distance_to_polygon

GRAVITY = 9.81


@dataclass(frozen=True)
class ZmpSample:
    """Per source frame: CoM (world, m) and its ZMP offset D at the original speed (m)."""

    com: np.ndarray  # (3,)
    offset: np.ndarray  # (2,) ZMP - c_xy at rate r = 1


class CentroidalModel:
    """Pinocchio model of ``robot`` standing on its default leg pose (base fixed in the world)."""

    def __init__(self, robot: RobotDescription, payload_kg: float = 0.0):
        import pinocchio as pin

        from top_core.model import build_spec

        spec = build_spec(robot)
        self._pin = pin
        with tempfile.TemporaryDirectory() as tmp:  # pinocchio parses MJCF from a file
            path = os.path.join(tmp, "robot.xml")
            with open(path, "w", encoding="utf-8") as f:
                f.write(spec.to_xml())
            self.model = pin.buildModelFromMJCF(path)
        # each palm (the hand site) as (parent joint, parent frame, placement in the joint's frame)
        offset = np.asarray(robot.hand_site_offset, dtype=np.float64)
        palms = []
        for body in robot.hand_bodies:
            parent = self.model.getFrameId(body)
            frame = self.model.frames[parent]
            palms.append((frame.parentJoint, parent, pin.SE3(np.eye(3), frame.placement.act(offset))))
        if payload_kg > 0.0:
            # the payload body of build_spec loses its inertia in MJCF export (a body with no geom
            # and no joint), so it goes onto the hands' joints here: a point mass at each palm, as
            # the simulator's compiled model has it
            point = pin.Inertia(payload_kg, np.zeros(3), np.eye(3) * 1e-5)
            for joint, _, placement in palms:
                self.model.appendBodyToJoint(joint, point, placement)
        # an operational frame at each palm: where a held object's weight acts
        op = pin.FrameType.OP_FRAME
        self._palms = [
            self.model.addFrame(pin.Frame(f"palm_{i}", joint, parent, placement, op))
            for i, (joint, parent, placement) in enumerate(palms)
        ]
        self.data = self.model.createData()
        self.robot = robot
        self.payload_kg = float(payload_kg)
        self.mass = float(pin.computeTotalMass(self.model))
        # control order -> pinocchio q / v addresses (the free flyer takes q[0:7], v[0:6])
        self._q_idx = np.array([self.model.joints[self.model.getJointId(n)].idx_q for n in robot.joint_names])
        self._v_idx = np.array([self.model.joints[self.model.getJointId(n)].idx_v for n in robot.joint_names])
        self._upper = robot.upper_indices
        self.q0 = np.zeros(self.model.nq)
        self.q0[6] = 1.0  # identity quaternion (x, y, z, w)
        self.q0[self._q_idx] = robot.default_positions
        self.q0[2] = robot.default_base_height
        self._soles = self._sole_points(spec)
        feet = self.sole_points_world(self.q0)
        self.sole_height = float(feet[:, 2].min())
        self.support_polygon = convex_hull_2d(feet[:, :2])
        self._edges = _halfplanes(self.support_polygon)

    @staticmethod
    def _sole_points(spec) -> dict[str, np.ndarray]:
        """Contact points of each foot in its body frame: the bottoms of the foot's collision
        spheres (the G1's soles are four small spheres at the corners)."""
        import mujoco

        out = {}
        for body in spec.bodies:
            pts = [
                np.array(g.pos) - np.array([0.0, 0.0, g.size[0]])
                for g in body.geoms
                if g.type == mujoco.mjtGeom.mjGEOM_SPHERE and (g.contype or g.conaffinity)
            ]
            if pts:
                out[body.name] = np.array(pts)
        return out

    def sole_points_world(self, q: np.ndarray) -> np.ndarray:
        """The soles' contact points (world, m) at configuration ``q``."""
        pin = self._pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pts: list[np.ndarray] = []
        for name in self.robot.foot_bodies:
            if name not in self._soles or not self.model.existFrame(name):
                from top_core.errors import UnknownNameError

                raise UnknownNameError("foot body with collision spheres", name, sorted(self._soles))
            placement = self.data.oMf[self.model.getFrameId(name)]
            pts.extend(placement.act(p) for p in self._soles[name])
        return np.array(pts)

    def configuration(self, upper_q: np.ndarray) -> np.ndarray:
        q = self.q0.copy()
        q[self._q_idx[self._upper]] = upper_q
        return q

    def measured_configuration(self, q: np.ndarray, base_quat_wxyz: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio q of the measured joints ``q`` (27,, control order) with the base at the
        stance height and at the IMU's orientation (MuJoCo w, x, y, z; upright when None)."""
        out = self.q0.copy()
        out[self._q_idx] = q
        if base_quat_wxyz is not None:
            w, x, y, z = np.asarray(base_quat_wxyz, dtype=np.float64) / np.linalg.norm(base_quat_wxyz)
            out[3:7] = (x, y, z, w)
        return out

    def gravity_torques(self, q_pin: np.ndarray) -> np.ndarray:
        """Joint torques (27,, control order) that hold the model still against gravity at ``q_pin``."""
        return np.asarray(self._pin.computeGeneralizedGravity(self.model, self.data, q_pin))[self._v_idx]

    def inverse_dynamics(self, q_pin: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Joint torques (27,, control order) of the joints moving at ``dq`` and accelerating at
        ``ddq`` (27,, control order) at ``q_pin``, the base at rest (RNEA)."""
        v = np.zeros(self.model.nv)
        a = np.zeros(self.model.nv)
        v[self._v_idx] = dq
        a[self._v_idx] = ddq
        return np.asarray(self._pin.rnea(self.model, self.data, q_pin, v, a))[self._v_idx]

    def palm_jacobians_z(self, q_pin: np.ndarray) -> np.ndarray:
        """The rows of the palms' world-z Jacobians over the joints (2, 27, control order) at
        ``q_pin``: holding a weight of 1 N at palm h takes the joint torques ``jz[h]`` beyond
        :meth:`gravity_torques`."""
        pin = self._pin
        pin.computeJointJacobians(self.model, self.data, q_pin)
        pin.updateFramePlacements(self.model, self.data)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return np.array([pin.getFrameJacobian(self.model, self.data, f, world)[2, self._v_idx] for f in self._palms])

    def com_and_palms(self, upper_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The CoM (3,) and the palms' positions (2, 3), world, of the stance with ``upper_q``
        (one forward-kinematics pass)."""
        pin = self._pin
        c = np.array(pin.centerOfMass(self.model, self.data, self.configuration(upper_q)))
        pin.updateFramePlacements(self.model, self.data)
        return c, np.array([self.data.oMf[f].translation for f in self._palms])

    def com(self, upper_q: np.ndarray) -> np.ndarray:
        return np.array(self._pin.centerOfMass(self.model, self.data, self.configuration(upper_q)))

    def sample(self, upper_q: np.ndarray, upper_dq: np.ndarray, upper_ddq: np.ndarray) -> ZmpSample:
        """CoM and ZMP offset of one reference frame at the original speed (legs at the stance)."""
        pin = self._pin
        q = self.configuration(upper_q)
        v = np.zeros(self.model.nv)
        a = np.zeros(self.model.nv)
        v[self._v_idx[self._upper]] = upper_dq
        a[self._v_idx[self._upper]] = upper_ddq
        pin.computeCentroidalMomentumTimeVariation(self.model, self.data, q, v, a)
        c = np.array(self.data.com[0])
        dh = self.data.dhg
        cdd = np.array(dh.linear) / self.mass
        ldot = np.array(dh.angular)
        h = c[2] - self.sole_height
        # the soles unload as c''_z approaches -g: floored at 0.1 g (a huge offset, never a sign flip)
        denom = max(GRAVITY + cdd[2], 0.1 * GRAVITY)
        offset = np.array([-(h * cdd[0] + ldot[1] / self.mass) / denom, -(h * cdd[1] - ldot[0] / self.mass) / denom])
        return ZmpSample(com=c, offset=offset)

    def margin(self, point_xy: np.ndarray) -> float:
        """Signed distance (m) of a ground point to the support polygon; positive inside."""
        return signed_distance_to_polygon(np.asarray(point_xy, dtype=np.float64), self.support_polygon)

    def max_rate_squared(self, s: ZmpSample, margin: float) -> float:
        """The largest r^2 for which c_xy + r^2 D keeps ``margin`` (m) to every polygon edge;
        0 when even the static pose does not keep it, inf when D points nowhere outward."""
        n, b = self._edges
        slack = b - margin - n @ s.com[:2]
        if np.any(slack < 0.0):
            return 0.0
        out = n @ s.offset
        grow = out > 1e-12
        return float(np.min(slack[grow] / out[grow])) if np.any(grow) else float("inf")


def _halfplanes(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(outward unit normals (k, 2), offsets (k,)) of a CCW convex polygon: inside is n.p <= b."""
    poly = np.asarray(polygon, dtype=np.float64)
    if len(poly) < 3:
        raise ValueError(f"support polygon has {len(poly)} vertices; need at least 3")
    e = np.roll(poly, -1, axis=0) - poly
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n, np.einsum("ij,ij->i", n, poly)
