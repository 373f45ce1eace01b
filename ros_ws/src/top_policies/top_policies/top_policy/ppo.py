"""PPO from rsl-rl-lib with the paper's supervised term:

    L_total = 0.1 L_sup + 0.5 L_RL,

L_sup being the negative log-likelihood, under the current policy, of the initial guess (the
original timing, dt = 0.01 for every chunk entry, or the guide's own chunk), dropped for
transitions of episodes that end in a fall. With ``target`` "labels" the guess is per tick: the
speed-limit chunk at the training clip's timing label (:mod:`top_policies.top_policy.labels`),
which the env hands over in its "sup_target" observation group. Equivalently
L_RL + (0.1 / 0.5) L_sup up to the overall scale, which Adam ignores.

NOTE: rsl_rl's PPO.update adds ``coeff * compute_loss(actor, batch, n)`` of its auxiliary-loss
extension (the seam its symmetry extension uses) to the PPO loss inside the same backward pass.
We plug the supervised term into that seam rather than fork PPO.update; the term is computed
from the same forward pass PPO just ran on the minibatch.

Fall masking ("dropped on episodes where the robot falls"), two ways (``supervised_masking``):
- "rollout": transitions are masked retroactively once
  their episode's end is seen in the same rollout; the mask travels with the observations
  ("sup_mask" group) so minibatch shuffling keeps it aligned. A rollout is 24 ticks (0.48 s) and
  an episode up to 750, so most steps of a falling episode are never masked (the mask share
  stays ~0.98 while a third of the episodes fall).
- "episode": every tick's observation is kept per environment until its episode ends; episodes
  that end in a fall are discarded, the others go into a replay of finished non-falling
  episodes (:class:`StandingEpisodeReplay`), and L_sup is the NLL of the initial guess on a
  sample of that replay, as large as PPO's minibatch. The NLL of a fixed target needs only the
  observation, so replayed (older) observations are as valid as the current rollout's.

``supervised_std_grad`` False stops L_sup's gradient into the action std: rsl_rl's std is one
parameter for all states, and the NLL of dt = 0.01 pulls it towards |mean - guess|, so as the
mean reached the guess on the easy clips the supervised term shrank the exploration on the
hard ones too. With the gradient stopped, L_sup moves only the mean; PPO and its entropy
bonus own the std.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from rsl_rl.algorithms import PPO

from top_policies.top_policy.env import INITIAL_GUESS_ACTION  # the original-timing guide's guess

# "mean": NLL per predicted dt (the joint NLL of the chunk divided by N); "sum": the joint NLL.
SUPERVISED_REDUCTIONS = ("mean", "sum")
SUPERVISED_MASKINGS = ("rollout", "episode")
# "guess": the constant initial guess of the guide; "labels": per tick, the speed-limit chunk at
# the clip's timing label (top_policy/labels.py), carried by the env's "sup_target" group.
SUPERVISED_TARGETS = ("guess", "labels")


class StandingEpisodeReplay:
    """Observations of finished episodes that did not end in a fall, for L_sup.

    ``record`` takes each tick's observations (num_envs, obs_dim) with that tick's done / fell
    flags; an episode's observations move into a ring buffer of ``capacity`` rows when it ends
    without a fall and are dropped when it falls. ``kept_share`` is the share of finished-episode
    ticks kept (the episode-level counterpart of the rollout mask share).
    """

    def __init__(self, capacity: int, max_episode_ticks: int, seed: int = 0):
        if capacity < 1 or max_episode_ticks < 1:
            from top_core.errors import ConfigError

            raise ConfigError(
                f"StandingEpisodeReplay: capacity={capacity} and max_episode_ticks={max_episode_ticks} "
                "must both be >= 1"
            )
        self.capacity, self.max_len = capacity, max_episode_ticks
        self._episode: torch.Tensor | None = None  # (num_envs, max_len, obs_dim)
        self._len: torch.Tensor | None = None
        self.buffer: torch.Tensor | None = None
        self.size = 0
        self._head = 0
        self.kept_ticks = 0
        self.finished_ticks = 0
        self._gen = torch.Generator().manual_seed(seed)

    @property
    def kept_share(self) -> float:
        return self.kept_ticks / self.finished_ticks if self.finished_ticks else 1.0

    def record(self, obs: torch.Tensor, dones: torch.Tensor, fell: torch.Tensor) -> None:
        obs = obs.detach().float()
        n, d = obs.shape
        if self._episode is None:
            self._episode = torch.zeros(n, self.max_len, d)
            self._len = torch.zeros(n, dtype=torch.long)
            self.buffer = torch.zeros(self.capacity, d)
        rows = torch.arange(n)
        # an episode longer than max_len keeps its newest max_len ticks (ring per env)
        self._episode[rows, self._len % self.max_len] = obs
        self._len += 1
        for i in torch.nonzero(dones.bool().reshape(-1)).reshape(-1).tolist():
            length = int(self._len[i])
            kept = min(length, self.max_len)
            self.finished_ticks += length
            if not bool(fell.reshape(-1)[i]):
                self.kept_ticks += length
                start = length % self.max_len if length > self.max_len else 0  # oldest kept tick
                self._push(torch.roll(self._episode[i, :kept], -start, dims=0))
            self._len[i] = 0

    def _push(self, rows: torch.Tensor) -> None:
        rows = rows[-self.capacity :]
        k = len(rows)
        idx = (self._head + torch.arange(k)) % self.capacity
        self.buffer[idx] = rows
        self._head = (self._head + k) % self.capacity
        self.size = min(self.size + k, self.capacity)

    def sample(self, n: int) -> torch.Tensor | None:
        if self.size == 0:
            return None
        return self.buffer[torch.randint(self.size, (n,), generator=self._gen)]


class SupervisedTimingTerm:
    """Auxiliary-loss extension: NLL of the initial-guess action, dropped on falling episodes.

    With ``replay`` set ("episode" masking) the NLL is taken on a sample of the replay's
    observations; without it on PPO's minibatch, weighted by its "sup_mask" group.
    """

    use_mirror_loss = True  # rsl_rl's flag for "add coeff * compute_loss to the PPO loss"

    def __init__(
        self,
        coeff: float,
        num_actions: int,
        reduction: str = "sum",
        std_grad: bool = True,
        replay: StandingEpisodeReplay | None = None,
        obs_groups: tuple[str, ...] = ("policy",),
        guess_action: float = INITIAL_GUESS_ACTION,
        target: str = "guess",
    ):
        if target not in SUPERVISED_TARGETS:
            from top_core.errors import UnknownNameError

            raise UnknownNameError("supervised_target", target, SUPERVISED_TARGETS)
        self.target = target
        if reduction not in SUPERVISED_REDUCTIONS:
            from top_core.errors import UnknownNameError

            raise UnknownNameError("supervised_reduction", reduction, SUPERVISED_REDUCTIONS)
        self.mirror_loss_coeff = coeff
        self.num_actions = num_actions
        self.guess_action = guess_action
        self.reduction = reduction
        self.std_grad = std_grad
        self.replay = replay
        self.obs_groups = tuple(obs_groups)
        self._group_dims: list[int] | None = None
        self.last_mask_share = 1.0

    def augment_batch(self, batch, original_batch_size: int) -> None:  # no data augmentation
        return None

    def record(self, observations, dones: torch.Tensor, fell: torch.Tensor) -> None:
        """One tick of the actor's observations (TensorDict) and its episode ends, for the replay."""
        if self.replay is None:
            return
        parts = [observations[g] for g in self.obs_groups]
        self._group_dims = [p.shape[-1] for p in parts]
        if self.target == "labels":  # the target travels with its observation, last
            parts.append(observations["sup_target"])
        self.replay.record(torch.cat(parts, dim=-1), dones, fell)

    def _guess_nll(self, actor, n: int, guess: torch.Tensor | None = None) -> torch.Tensor:
        """(n,) joint NLL of the target actions (default: the constant initial guess) under the
        actor's current output distribution."""
        if guess is None:
            guess = torch.full((n, self.num_actions), self.guess_action, dtype=torch.float32)
        if self.std_grad:
            return -actor.get_output_log_prob(guess)[:n]
        mean, std = actor.output_mean[:n], actor.output_std[:n].detach()
        return -torch.distributions.Normal(mean, std).log_prob(guess).sum(-1)

    def compute_loss(self, actor, batch, original_batch_size: int) -> torch.Tensor:
        n = original_batch_size
        if self.replay is not None:
            x = self.replay.sample(n)
            self.last_mask_share = self.replay.kept_share
            if x is None:  # no episode has finished standing yet
                return torch.zeros(())
            from tensordict import TensorDict

            target = None
            if self.target == "labels":
                x, target = x[:, : -self.num_actions], x[:, -self.num_actions :]
            groups = dict(zip(self.obs_groups, torch.split(x, self._group_dims, dim=-1), strict=True))
            actor(TensorDict(groups, batch_size=[n]), stochastic_output=True)  # sets the distribution
            nll = self._guess_nll(actor, n, target)
            mask = torch.ones(n)
        else:
            target = batch.observations["sup_target"][:n].float() if self.target == "labels" else None
            nll = self._guess_nll(actor, n, target)  # PPO's forward on this minibatch
            mask = batch.observations["sup_mask"][:n].reshape(-1).float()
            self.last_mask_share = float(mask.mean())
        if self.reduction == "mean":
            nll = nll / self.num_actions
        return (nll * mask).sum() / mask.sum().clamp(min=1.0)


@dataclass(frozen=True)
class SupervisedSettings:
    """How TopPPO adds the supervised term (TopTrainConfig's supervised_* keys, resolved)."""

    coef: float = 0.1  # L_total = coef * L_sup + rl_coef * L_RL
    rl_coef: float = 0.5
    reduction: str = "sum"
    masking: str = "rollout"
    std_grad: bool = True
    replay_capacity: int = 30_000
    max_episode_ticks: int = 751  # observations of one episode; the trainer sets episode_ticks + 1
    guess_action: float = INITIAL_GUESS_ACTION
    target: str = "guess"


class TopPPO(PPO):
    """rsl_rl PPO + the supervised term, weighted coef / rl_coef. rsl_rl builds it from the
    runner config's "algorithm" section, whose "supervised" entry (a :class:`SupervisedSettings`
    as a dict) configures the term."""

    def __init__(self, actor, critic, storage, supervised: dict | None = None, **kwargs):
        cfg = self.settings = SupervisedSettings(**(supervised or {}))
        if cfg.masking not in SUPERVISED_MASKINGS:
            from top_core.errors import UnknownNameError

            raise UnknownNameError("supervised_masking", cfg.masking, SUPERVISED_MASKINGS)
        super().__init__(actor, critic, storage, **kwargs)
        replay = StandingEpisodeReplay(cfg.replay_capacity, cfg.max_episode_ticks) if cfg.masking == "episode" else None
        self.symmetry = SupervisedTimingTerm(
            cfg.coef / cfg.rl_coef,
            actor.output_dim if hasattr(actor, "output_dim") else storage.actions.shape[-1],
            cfg.reduction,
            cfg.std_grad,
            replay,
            tuple(getattr(actor, "obs_groups", ("policy",))),
            cfg.guess_action,
            cfg.target,
        )
        self._fell: list[torch.Tensor] = []

    def process_env_step(self, obs, rewards, dones, extras) -> None:
        fell = dones.bool() & ~extras["time_outs"].bool()
        if self.symmetry.replay is None:
            self._fell.append(fell.clone())  # "rollout" masking, applied in compute_returns
        else:
            self.symmetry.record(self.transition.observations, dones, fell)
        super().process_env_step(obs, rewards, dones, extras)

    def compute_returns(self, obs) -> None:
        self._mask_falling_episodes()
        super().compute_returns(obs)

    def _mask_falling_episodes(self) -> None:
        """sup_mask = 0 for every stored step of an episode that ends in a fall within this rollout."""
        st = self.storage
        if not self._fell:
            return
        fell = torch.stack(self._fell)  # (T, N) fall at step t
        dones = st.dones.reshape(fell.shape).bool()
        mask = torch.ones_like(fell, dtype=torch.float32)
        ending_in_fall = torch.zeros(fell.shape[1], dtype=torch.bool)
        for t in range(fell.shape[0] - 1, -1, -1):  # walk back: an episode's steps precede its end
            ending_in_fall = torch.where(dones[t], fell[t], ending_in_fall)
            mask[t] = torch.where(ending_in_fall, 0.0, 1.0)
        st.observations["sup_mask"][:] = mask.unsqueeze(-1)
        self._fell.clear()
