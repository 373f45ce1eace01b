"""rsl_rl VecEnv adapter of TopEnv."""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from top_policies.lower_body.vecenv import LowerBodyVecEnv


class TopVecEnv(LowerBodyVecEnv):
    """Same adapter as the lower body's; adds the supervised term's mask and target groups and TOP's logs."""

    def _wrap(self, obs, critic) -> TensorDict:
        return TensorDict(
            {
                "policy": torch.from_numpy(obs),
                "critic": torch.from_numpy(critic),
                "sup_mask": torch.ones(self.num_envs, 1),
                # the supervised term's target actions (the guess, or the clip's timing label)
                "sup_target": torch.from_numpy(self.env.sup_target.copy()),
            },
            batch_size=[self.num_envs],
        )

    def step(self, actions: torch.Tensor):
        obs, critic, rew, done, info = self.env.step(actions.detach().cpu().numpy())
        self.episode_length_buf = torch.from_numpy(self.env.ticks.copy())
        self._obs = self._wrap(obs, critic)
        log = {f"/reward/{k}": float(np.mean(v)) for k, v in info["parts"].items()}
        log["/top/dt_mean"] = float(np.mean(info["dt"]))
        log["/top/fall_rate"] = float(np.mean(info["fallen"]))
        extras = {"time_outs": torch.from_numpy(info["timeout"].astype(np.float32)), "log": log}
        return self._obs, torch.from_numpy(rew), torch.from_numpy(done.astype(np.float32)), extras
