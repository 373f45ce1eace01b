"""rsl_rl VecEnv adapter around the numpy LowerBodyEnv (torch only here)."""

from __future__ import annotations

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from top_core.config import to_dict
from top_policies.lower_body.env import LowerBodyEnv


class LowerBodyVecEnv(VecEnv):
    def __init__(self, env: LowerBodyEnv):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = env.num_actions
        self.max_episode_length = env.max_ticks
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        self.device = "cpu"
        self.cfg = to_dict(env.cfg)
        self._obs = self._wrap(*env.observe())

    def _wrap(self, obs: np.ndarray, critic: np.ndarray) -> TensorDict:
        return TensorDict(
            {"policy": torch.from_numpy(obs), "critic": torch.from_numpy(critic)}, batch_size=[self.num_envs]
        )

    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor):
        obs, critic, rew, done, info = self.env.step(actions.detach().cpu().numpy())
        self.episode_length_buf = torch.from_numpy(self.env.ticks.copy())
        self._obs = self._wrap(obs, critic)
        extras = {"time_outs": torch.from_numpy(info["timeout"].astype(np.float32))}
        log = {}
        if "episode" in info:
            log.update({f"/reward/{k}": v for k, v in info["episode"].items()})
        log["/curriculum/alpha_mean"] = float(self.env.alpha.mean())
        log["/episode/fall_rate"] = float(info["fallen"].mean())
        extras["log"] = log
        return self._obs, torch.from_numpy(rew), torch.from_numpy(done.astype(np.float32)), extras
