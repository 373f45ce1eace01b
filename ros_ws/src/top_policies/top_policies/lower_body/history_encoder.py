"""A history encoding for the lower-body actor, in the spirit of the hybrid internal model (HIM,
Long et al. 2023) that the paper cites for its balance policy.

The actor's observation vector is unchanged (proprio, goal, latent, then the previous H proprio
frames, see observation.py), so the environment, the exported ONNX input and the node need no
change. Inside the actor the H + 1 proprio frames (current and history) go through an encoder
MLP that outputs

- an explicit estimate of the base linear velocity (3), which the robot does not observe,
  regressed on the simulator's true velocity (a privileged column of the critic's observation);
- an implicit embedding (``embedding_dim``, L2-normalised), trained as HIM trains it: by swapped
  prototype assignment (SwAV) against the embedding of the *next* proprio frame through a target
  encoder, so that histories leading to similar next states share prototypes;

and the policy MLP reads the current proprio, goal and latent plus these two estimates, not the
raw history. As in HIM the estimates enter the policy detached: PPO's loss does not shape the
encoder, only its own estimation loss does, with its own optimiser, after each PPO update over the
same rollout (:class:`HistoryEstimatorPPO`).

How we read HIM where we depart from it: HIM's target encoder sees the next observation including
the privileged velocity; ours sees the next proprio frame only (the velocity has its own
regression). Its prototype count and temperature are HIM's defaults (32, 0.2); Sinkhorn-Knopp
runs 3 iterations at epsilon 0.05 as in SwAV.
"""

from __future__ import annotations

import copy

import torch
import torch.nn as nn
import torch.nn.functional as F
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP
from tensordict import TensorDict

VELOCITY_DIM = 3


class HistoryEncoderModel(MLPModel):
    """An rsl_rl MLPModel whose MLP reads [current proprio, goal, latent, v_hat, e] where v_hat and
    e come from an encoder over the proprio history (see the module docstring)."""

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        proprio_dim: int,
        history: int,
        encoder_dims: tuple[int, ...] | list[int] = (128, 64),
        embedding_dim: int = 16,
        num_prototypes: int = 32,
        **kwargs,
    ) -> None:
        if history < 1:
            raise ValueError(f"history encoder: history={history}; it needs at least one previous frame")
        # read by _get_latent_dim() during MLPModel.__init__
        self.proprio_dim, self.history, self.embedding_dim = int(proprio_dim), int(history), int(embedding_dim)
        super().__init__(obs, obs_groups, obs_set, output_dim, **kwargs)
        if self.obs_dim <= self.history * self.proprio_dim:
            raise ValueError(
                f"history encoder: observation of {self.obs_dim} values cannot hold {self.history} history "
                f"frames of {self.proprio_dim}"
            )
        activation = kwargs.get("activation", "elu")
        frames = (self.history + 1) * self.proprio_dim
        self.history_encoder = MLP(frames, VELOCITY_DIM + self.embedding_dim, tuple(encoder_dims), activation)
        self.target_encoder = MLP(self.proprio_dim, self.embedding_dim, tuple(encoder_dims), activation)
        self.prototypes = nn.Linear(self.embedding_dim, int(num_prototypes), bias=False)

    def _get_latent_dim(self) -> int:
        return self.obs_dim - self.history * self.proprio_dim + VELOCITY_DIM + self.embedding_dim

    @property
    def cut(self) -> int:
        """Where the history frames start in the observation vector."""
        return self.obs_dim - self.history * self.proprio_dim

    def _split(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return split_frames(x, self.cut, self.proprio_dim)

    def estimate(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised observation -> (velocity estimate, unit embedding)."""
        return estimates(self.history_encoder, self._split(x)[1])

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Normalised observation -> the policy MLP's input (estimates detached)."""
        return policy_input(self.history_encoder, x, self.cut, self.proprio_dim)

    def get_latent(self, obs: TensorDict, masks=None, hidden_state=None) -> torch.Tensor:
        return self.encode(self.normalized(obs))

    def normalized(self, obs: TensorDict) -> torch.Tensor:
        return self.obs_normalizer(torch.cat([obs[g] for g in self.obs_groups], dim=-1))

    def estimation_loss(
        self, x: torch.Tensor, x_next: torch.Tensor, velocity: torch.Tensor, temperature: float = 0.2
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(velocity MSE, swapped-assignment loss) for normalised observations x, their successors
        x_next (the same env one tick later) and the true base velocity."""
        v, e = self.estimate(x)
        vel_loss = F.mse_loss(v, velocity)
        with torch.no_grad():
            w = F.normalize(self.prototypes.weight, dim=-1)
            self.prototypes.weight.copy_(w)
        f = F.normalize(self.target_encoder(x_next[..., : self.proprio_dim]), dim=-1)
        s, t = self.prototypes(e), self.prototypes(f)
        with torch.no_grad():
            q_s, q_t = sinkhorn(s), sinkhorn(t)
        swap = -0.5 * (
            (q_t * F.log_softmax(s / temperature, dim=-1)).sum(-1).mean()
            + (q_s * F.log_softmax(t / temperature, dim=-1)).sum(-1).mean()
        )
        return vel_loss, swap

    def estimator_parameters(self) -> list[nn.Parameter]:
        return [
            *self.history_encoder.parameters(),
            *self.target_encoder.parameters(),
            *self.prototypes.parameters(),
        ]

    def as_onnx(self, verbose: bool) -> nn.Module:
        return _OnnxHistoryModel(self)

    def as_jit(self) -> nn.Module:
        return _OnnxHistoryModel(self)


def split_frames(x: torch.Tensor, cut: int, proprio_dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Normalised observation -> (current part, the H + 1 proprio frames oldest first)."""
    return x[..., :cut], torch.cat([x[..., cut:], x[..., :proprio_dim]], dim=-1)


def estimates(encoder: nn.Module, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    out = encoder(frames)
    return out[..., :VELOCITY_DIM], F.normalize(out[..., VELOCITY_DIM:], dim=-1)


def policy_input(encoder: nn.Module, x: torch.Tensor, cut: int, proprio_dim: int) -> torch.Tensor:
    current, frames = split_frames(x, cut, proprio_dim)
    v, e = estimates(encoder, frames)
    return torch.cat([current, v.detach(), e.detach()], dim=-1)


def sinkhorn(scores: torch.Tensor, epsilon: float = 0.05, iterations: int = 3) -> torch.Tensor:
    """SwAV's Sinkhorn-Knopp, in the log domain (no underflow at any score range): (B, K) scores
    -> soft assignments of each sample to the prototypes (rows sum to 1), each prototype used
    about equally over the batch."""
    b, k = scores.shape
    log_q = scores / epsilon
    for _ in range(iterations):
        log_q = log_q - torch.logsumexp(log_q, dim=0, keepdim=True) - torch.log(torch.tensor(float(k)))
        log_q = log_q - torch.logsumexp(log_q, dim=1, keepdim=True) - torch.log(torch.tensor(float(b)))
    return torch.exp(log_q) * b


class _OnnxHistoryModel(nn.Module):
    """Deterministic export: observation vector in, actions out (normaliser, encoder and MLP)."""

    is_recurrent = False

    def __init__(self, model: HistoryEncoderModel) -> None:
        super().__init__()
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer)
        self.history_encoder = copy.deepcopy(model.history_encoder)
        self.mlp = copy.deepcopy(model.mlp)
        self.deterministic_output = model.distribution.as_deterministic_output_module()
        self.cut, self.proprio_dim, self.input_size = model.cut, model.proprio_dim, model.obs_dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.obs_normalizer(x)
        return self.deterministic_output(self.mlp(policy_input(self.history_encoder, x, self.cut, self.proprio_dim)))

    def get_dummy_inputs(self) -> tuple[torch.Tensor]:
        return (torch.zeros(1, self.input_size),)

    @property
    def input_names(self) -> list[str]:
        return ["obs"]

    @property
    def output_names(self) -> list[str]:
        return ["actions"]


class HistoryEstimatorPPO(PPO):
    """PPO whose actor is a :class:`HistoryEncoderModel`: after each PPO update, the encoder
    learns its estimation loss over the same rollout (its own Adam, ``estimator_epochs`` passes
    of ``num_mini_batches`` mini-batches). ``velocity_index`` is the first column of the true base
    velocity in the critic's observation."""

    def __init__(
        self,
        actor,
        critic,
        storage,
        velocity_index: int,
        estimator_learning_rate: float = 1e-3,
        estimator_epochs: int = 2,
        **kwargs,
    ) -> None:
        super().__init__(actor, critic, storage, **kwargs)
        if not isinstance(actor, HistoryEncoderModel):
            raise TypeError(f"HistoryEstimatorPPO needs a HistoryEncoderModel actor, got {type(actor).__name__}")
        self.velocity_index = int(velocity_index)
        self.estimator_epochs = int(estimator_epochs)
        self.estimator_optimizer = torch.optim.Adam(actor.estimator_parameters(), lr=estimator_learning_rate)
        self.last_estimation = {"velocity": float("nan"), "swap": float("nan")}

    def update(self) -> dict[str, float]:
        est = self._update_estimator()  # before PPO's update clears the rollout
        losses = super().update()
        losses.update({"estimator_velocity": est["velocity"], "estimator_swap": est["swap"]})
        return losses

    def _update_estimator(self) -> dict[str, float]:
        actor: HistoryEncoderModel = self._raw_actor
        st = self.storage
        obs = st.observations  # (T, N) TensorDict
        with torch.no_grad():
            x = actor.normalized(obs[:-1]).flatten(0, 1)
            x_next = actor.normalized(obs[1:]).flatten(0, 1)
            velocity = obs["critic"][:-1, :, self.velocity_index : self.velocity_index + VELOCITY_DIM].flatten(0, 1)
            # a transition whose env reset in between has no successor frame
            keep = (st.dones[:-1].flatten(0, 1).squeeze(-1) == 0).nonzero().squeeze(-1)
        if keep.numel() == 0:
            return self.last_estimation
        params = actor.estimator_parameters()
        trainable = [p.requires_grad for p in params]
        for p in params:
            p.requires_grad_(True)
        totals, n = [0.0, 0.0], 0
        try:
            for _ in range(self.estimator_epochs):
                for idx in keep[torch.randperm(keep.numel())].chunk(self.num_mini_batches):
                    vel_loss, swap = actor.estimation_loss(x[idx], x_next[idx], velocity[idx])
                    self.estimator_optimizer.zero_grad()
                    (vel_loss + swap).backward()
                    nn.utils.clip_grad_norm_(params, self.max_grad_norm)
                    self.estimator_optimizer.step()
                    totals[0] += vel_loss.item()
                    totals[1] += swap.item()
                    n += 1
        finally:
            for p, t in zip(params, trainable, strict=True):
                p.requires_grad_(t)
        self.last_estimation = {"velocity": totals[0] / n, "swap": totals[1] / n}
        return self.last_estimation

    def save(self) -> dict:
        saved = super().save()
        saved["estimator_optimizer_state_dict"] = self.estimator_optimizer.state_dict()
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        it = super().load(loaded_dict, load_cfg, strict)
        if "estimator_optimizer_state_dict" in loaded_dict:
            self.estimator_optimizer.load_state_dict(loaded_dict["estimator_optimizer_state_dict"])
        return it
