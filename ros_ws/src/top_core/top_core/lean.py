"""Stance lean: keep the static centre of mass over the feet by leaning the body about the ankles.

A lower body that holds the stance pivots about the ankles as a rigid body: where the arms and
whatever the hands hold put the whole-body CoM decides how much of the feet is left for the
motion's dynamics. With 3 kg at each palm the reach and handover clips of set M bring the static
CoM to the toe line (docs/lower_recipes/payload_static_margin_M.md), where no ankle torque holds
it: moving the CoM back then takes the CoP ahead of the toes. Leaning early, while the arms move,
keeps the CoM over the middle of the feet instead.

Each control tick, from what a real G1 measures (joint positions, the motors' torque estimates,
the IMU's orientation):

1. **Payload per hand.** The upper-body joints' torque beyond what the model itself needs (RNEA:
   gravity, and the joints' measured velocity and acceleration, the latter a low-passed finite
   difference), on each arm, is fitted by a weight at its palm (least squares on the palm's
   world-z Jacobian row): ``m_h = (jz_h . r_h) / (g |jz_h|^2)``, low-passed and clipped to
   ``[0, max_payload_kg]``. The payload is unknown to every policy; this is its only estimate.
   Fast arm motion leaves a few tenths of a kilogram of spurious payload (set T at the original
   speed: median 0.1-0.3 kg a hand), which leans the body by a few milliradians more.
2. **Static CoM of the stance.** The model's CoM with the measured upper body and the legs at the
   stance, the estimated payloads added at the palms (pinocchio, :mod:`top_core.centroidal`).
3. **Lean.** The ankle-pitch offset that rotates that CoM, about the ankles, over the centre of the
   support polygon: ``(c_x - s_x) / h`` (h the CoM's height over the soles), low-passed and
   clipped to ``max_lean``; the same offset goes onto both ankle-pitch targets.

Only the sagittal lean is made: the two feet already span 0.2-0.3 m sideways and no clip of the
evaluation sets brings its static CoM near their outer edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from top_core.centroidal import GRAVITY, CentroidalModel
from top_core.config import check_range
from top_core.robots.description import RobotDescription


@dataclass(frozen=True)
class LeanConfig:
    payload_time_constant: float = 0.3  # s, low-pass of the payload estimate
    lean_time_constant: float = 0.2  # s, low-pass of the lean (the arms' own motion is faster)
    max_lean: float = 0.12  # rad of ankle pitch (~8 cm of CoM at the G1's 0.68 m)
    max_payload_kg: float = 5.0  # per hand

    def __post_init__(self):
        check_range("payload_time_constant", self.payload_time_constant, 0.0, 10.0)
        check_range("lean_time_constant", self.lean_time_constant, 0.0, 10.0)
        check_range("max_lean", self.max_lean, 0.0, 0.3)
        check_range("max_payload_kg", self.max_payload_kg, 0.0, 20.0)


def _smoothing(time_constant: float, period: float) -> float:
    """Per-tick weight of a first-order low-pass (1 = no smoothing)."""
    return 1.0 if time_constant <= 0.0 else 1.0 - float(np.exp(-period / time_constant))


class StanceLean:
    """Ankle-pitch offsets (12,, leg order) that lean the stance over its feet; see the module doc."""

    def __init__(
        self,
        robot: RobotDescription,
        control_period: float,
        config: LeanConfig | None = None,
        model: CentroidalModel | None = None,
    ):
        """``model``: a CentroidalModel of ``robot`` without payload to share (a batch of leans
        runs one after the other on one pinocchio model); default: its own."""
        check_range("control_period", control_period, 1e-4, 1.0)
        self.config = config or LeanConfig()
        self.robot = robot
        if model is not None and (model.robot.name != robot.name or model.payload_kg != 0.0):
            raise ValueError(
                f"stance lean: the shared model is {model.robot.name}'s with {model.payload_kg} kg a hand; "
                f"expected {robot.name}'s without payload (the lean estimates the payload itself)"
            )
        self.model = model or CentroidalModel(robot)
        names = list(robot.joint_names)
        legs = list(robot.leg_indices)
        self._ankle_pitch = [legs.index(names.index(f"{s}_ankle_pitch_joint")) for s in ("left", "right")]
        upper = list(robot.upper_indices)
        # each arm's joints (control order): the shoulders through the wrists of that side
        self._arms = [np.array([i for i in upper if names[i].startswith(side + "_")]) for side in ("left", "right")]
        self._centre = self.model.support_polygon.mean(axis=0)
        self._a_payload = _smoothing(self.config.payload_time_constant, control_period)
        self._a_lean = _smoothing(self.config.lean_time_constant, control_period)
        self._period = float(control_period)
        self.reset()

    def reset(self) -> None:
        self.payload_kg = np.zeros(2)
        self.lean = 0.0
        self.offsets = np.zeros(len(self.robot.leg_indices))
        self._dq: np.ndarray | None = None
        self._ddq = np.zeros(len(self.robot.joint_names))

    def estimate_payload(
        self,
        q: np.ndarray,
        tau: np.ndarray,
        base_quat_wxyz: np.ndarray,
        dq: np.ndarray | None = None,
        ddq: np.ndarray | None = None,
    ) -> np.ndarray:
        """The weight (kg) each palm holds, fitted to the arms' torque beyond the model's own
        (gravity, and with ``dq``/``ddq`` the joints' motion) (unsmoothed)."""
        qp = self.model.measured_configuration(q, base_quat_wxyz)
        if dq is None:
            own = self.model.gravity_torques(qp)
        else:
            own = self.model.inverse_dynamics(qp, dq, np.zeros_like(dq) if ddq is None else ddq)
        r = np.asarray(tau, dtype=np.float64) - own
        jz = self.model.palm_jacobians_z(qp)
        out = np.zeros(2)
        for h, arm in enumerate(self._arms):
            phi = GRAVITY * jz[h, arm]
            den = float(phi @ phi)
            out[h] = float(phi @ r[arm]) / den if den > 1e-9 else 0.0
        return np.clip(out, 0.0, self.config.max_payload_kg)

    def static_com(self, upper_q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """CoM (world, m) of the stance with ``upper_q`` and ``payload_kg`` (2,) at the palms."""
        c, palms = self.model.com_and_palms(upper_q)
        m = np.asarray(payload_kg, dtype=np.float64)
        return (self.model.mass * c + m @ palms) / (self.model.mass + m.sum())

    def update(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, base_quat_wxyz: np.ndarray) -> np.ndarray:
        """One control tick: measured joint positions ``q``, velocities ``dq`` and torques ``tau``
        (27,, control order), the IMU orientation. Returns the leg-target offsets (12,); a
        non-finite input leaves them as they were."""
        q, dq, tau, quat = (np.asarray(x, dtype=np.float64) for x in (q, dq, tau, base_quat_wxyz))
        if not all(np.all(np.isfinite(x)) for x in (q, dq, tau, quat)) or float(np.linalg.norm(quat)) < 1e-6:
            return self.offsets
        if self._dq is not None:
            self._ddq += 0.5 * ((dq - self._dq) / self._period - self._ddq)
        self._dq = dq.copy()
        m = self.estimate_payload(q, tau, quat, dq, self._ddq)
        self.payload_kg += self._a_payload * (m - self.payload_kg)
        c = self.static_com(q[self.robot.upper_indices], self.payload_kg)
        h = max(float(c[2]) - self.model.sole_height, 0.1)
        want = float(np.clip((c[0] - self._centre[0]) / h, -self.config.max_lean, self.config.max_lean))
        self.lean += self._a_lean * (want - self.lean)
        self.offsets = np.zeros(len(self.robot.leg_indices))
        self.offsets[self._ankle_pitch] = self.lean
        return self.offsets
