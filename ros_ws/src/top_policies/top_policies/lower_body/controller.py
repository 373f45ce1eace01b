"""The lower-body policy as the node runs it: state in, leg targets out (pure, onnxruntime)."""

from __future__ import annotations

import numpy as np

from top_core.robots.description import RobotDescription
from top_policies.lower_body.observation import ObservationBuilder, leg_targets, projected_gravity_batch
from top_policies.lower_body.runtime import LowerBodyRuntime


class LowerBodyController:
    def __init__(self, runtime: LowerBodyRuntime, robot: RobotDescription):
        self.runtime = runtime
        self.robot = robot
        meta = runtime.meta
        self.builder = ObservationBuilder(
            robot, batch=1, history=int(meta["history"]), latent_dim=int(meta["latent_dim"])
        )
        if self.builder.layout.dim != runtime.obs_dim:
            from top_core.errors import ModelMetadataError

            raise ModelMetadataError(
                f"{runtime.path}: observation dim {runtime.obs_dim} does not match the builder's "
                f"{self.builder.layout.dim}"
            )
        self.last_action = np.zeros(12)

    @property
    def uses_latent(self) -> bool:
        return self.builder.layout.latent_dim > 0

    def reset(self) -> None:
        self.builder.reset()
        self.last_action[:] = 0.0

    def observation(self, q, dq, quat_wxyz, gyro, target_q, target_dq, target_ori6d, z=None) -> np.ndarray:
        """q, dq: (27,) control order; quat: IMU orientation w,x,y,z; gyro: base-frame rad/s;
        target_*: upper-body target (15,) and 6D orientation; z: latent (or None)."""
        g = projected_gravity_batch(np.asarray(quat_wxyz, dtype=np.float64)[None])
        p = self.builder.proprio(
            np.asarray(q)[None], np.asarray(dq)[None], g, np.asarray(gyro)[None], self.last_action[None]
        )
        return self.builder.build(
            p,
            np.asarray(target_ori6d)[None],
            np.asarray(target_q)[None],
            np.asarray(target_dq)[None],
            None if z is None else np.asarray(z)[None],
        )

    def step(self, *args, **kwargs) -> np.ndarray:
        """Leg position targets (12,) for this tick."""
        obs = self.observation(*args, **kwargs)
        action = self.runtime.act(obs)
        if not np.all(np.isfinite(action)):
            action = np.zeros(12)
        self.last_action = action
        return leg_targets(self.robot, action, self.runtime.action_scale)[0]
