"""PPO from rsl-rl-lib with the paper's supervised term:

    L_total = 0.1 L_sup + 0.5 L_RL,

L_sup being the negative log-likelihood, under the current policy, of the initial guess (the
original timing, dt = 0.01 for every chunk entry), dropped for transitions of episodes that end
in a fall. Equivalently L_RL + (0.1 / 0.5) L_sup up to the overall scale, which Adam ignores.

NOTE: rsl_rl's PPO.update adds ``coeff * compute_loss(actor, batch, n)`` of its auxiliary-loss
extension (the seam its symmetry extension uses) to the PPO loss inside the same backward pass.
We plug the supervised term into that seam rather than fork PPO.update; the term is computed
from the same forward pass PPO just ran on the minibatch.

Fall masking: transitions are masked retroactively once their episode's end is seen in the
rollout (a fall, not a timeout); the mask travels with the observations ("sup_mask" group) so
minibatch shuffling keeps it aligned.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO

from top_policies.top_policy.env import INITIAL_GUESS_ACTION

# "mean": NLL per predicted dt (the joint NLL of the chunk divided by N); "sum": the joint NLL.
SUPERVISED_REDUCTIONS = ("mean", "sum")


class SupervisedTimingTerm:
    """Auxiliary-loss extension: NLL of the initial-guess action, masked on falling episodes."""

    use_mirror_loss = True  # rsl_rl's flag for "add coeff * compute_loss to the PPO loss"

    def __init__(self, coeff: float, num_actions: int, reduction: str = "sum"):
        if reduction not in SUPERVISED_REDUCTIONS:
            from top_core.errors import UnknownNameError

            raise UnknownNameError("supervised_reduction", reduction, SUPERVISED_REDUCTIONS)
        self.mirror_loss_coeff = coeff
        self.num_actions = num_actions
        self.reduction = reduction
        self.last_mask_share = 1.0

    def augment_batch(self, batch, original_batch_size: int) -> None:  # no data augmentation
        return None

    def compute_loss(self, actor, batch, original_batch_size: int) -> torch.Tensor:
        n = original_batch_size
        guess = torch.full((n, self.num_actions), INITIAL_GUESS_ACTION, dtype=torch.float32)
        nll = -actor.get_output_log_prob(guess)[:n]  # joint over the chunk's N entries
        if self.reduction == "mean":
            nll = nll / self.num_actions
        mask = batch.observations["sup_mask"][:n].reshape(-1).float()
        self.last_mask_share = float(mask.mean())
        return (nll * mask).sum() / mask.sum().clamp(min=1.0)


class TopPPO(PPO):
    """rsl_rl PPO + the supervised term, weighted supervised_coef / rl_coef."""

    supervised_coef = 0.1
    rl_coef = 0.5
    supervised_reduction = "sum"

    def __init__(self, actor, critic, storage, **kwargs):
        super().__init__(actor, critic, storage, **kwargs)
        self.symmetry = SupervisedTimingTerm(self.supervised_coef / self.rl_coef, actor.output_dim
                                             if hasattr(actor, "output_dim") else storage.actions.shape[-1],
                                             self.supervised_reduction)
        self._fell: list[torch.Tensor] = []

    def process_env_step(self, obs, rewards, dones, extras) -> None:
        fell = dones.bool() & ~extras["time_outs"].bool()
        self._fell.append(fell.clone())
        super().process_env_step(obs, rewards, dones, extras)

    def compute_returns(self, obs) -> None:
        self._mask_falling_episodes()
        super().compute_returns(obs)

    def _mask_falling_episodes(self) -> None:
        """sup_mask = 0 for every stored step of an episode that ends in a fall within this rollout."""
        st = self.storage
        if not self._fell:
            return
        fell = torch.stack(self._fell)            # (T, N) fall at step t
        dones = st.dones.reshape(fell.shape).bool()
        mask = torch.ones_like(fell, dtype=torch.float32)
        ending_in_fall = torch.zeros(fell.shape[1], dtype=torch.bool)
        for t in range(fell.shape[0] - 1, -1, -1):   # walk back: an episode's steps precede its end
            ending_in_fall = torch.where(dones[t], fell[t], ending_in_fall)
            mask[t] = torch.where(ending_in_fall, 0.0, 1.0)
        st.observations["sup_mask"][:] = mask.unsqueeze(-1)
        self._fell.clear()
