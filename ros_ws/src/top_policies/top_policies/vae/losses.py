"""Losses of the motion prior and the cyclical KL weight.

Reconstruction (all MSE, weights in ``LossConfig``; both tensors are (B, T, O) in the
decoder's normalised output layout):

    rot = mean over frames of ||R(6D_hat) - R(6D)||_F^2 / 9   (Gram-Schmidt matrices)
    q   = mean of (q_hat - q)^2       (normalised units)
    dq  = mean of (dq_hat - dq)^2     (normalised units)
    recon = w_rot * rot + w_q * q + w_dq * dq

KL of the diagonal Gaussian posterior against N(0, I), summed over latent dimensions and
averaged over the batch. Total = recon + beta(step) * KL.

For a prediction rotated by angle a from the target, rot = 4 (1 - cos a) / 9.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from top_policies.vae.config import LossConfig
from top_policies.vae.features import FrameLayout
from top_policies.vae.model import sixd_to_matrix


@dataclass
class LossTerms:
    total: torch.Tensor
    recon: torch.Tensor
    rot: torch.Tensor
    q: torch.Tensor
    dq: torch.Tensor
    kl: torch.Tensor
    beta: float

    def items(self) -> dict[str, float]:
        return {
            "total": self.total.item(),
            "recon": self.recon.item(),
            "rot": self.rot.item(),
            "q": self.q.item(),
            "dq": self.dq.item(),
            "kl": self.kl.item(),
            "beta": self.beta,
        }


def reconstruction_terms(pred: torch.Tensor, target: torch.Tensor, layout: FrameLayout) -> dict[str, torch.Tensor]:
    """Per-term MSEs of (B, T, O) prediction against target."""
    o, q, dq = layout.out_orientation, layout.out_q, layout.out_dq
    r_hat, r = sixd_to_matrix(pred[..., o]), sixd_to_matrix(target[..., o])
    return {
        "rot": (r_hat - r).pow(2).mean(),
        "q": (pred[..., q] - target[..., q]).pow(2).mean(),
        "dq": (pred[..., dq] - target[..., dq]).pow(2).mean(),
    }


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, exp(logvar)) || N(0, I)), summed over the latent, averaged over the batch."""
    return (-0.5 * (1.0 + logvar - mu.pow(2) - logvar.exp()).sum(dim=-1)).mean()


def cyclical_beta(step: int, total_steps: int, beta_max: float = 0.002, cycles: int = 7, ratio: float = 0.5) -> float:
    """KL weight at optimiser ``step`` of ``total_steps``: ``cycles`` cycles, each ramping
    linearly from 0 to ``beta_max`` over its first ``ratio`` and holding beta_max after."""
    total_steps = max(int(total_steps), 1)
    period = total_steps / cycles
    tau = (step % period) / period if period > 0 else 1.0
    return float(beta_max * min(1.0, tau / ratio))


def vae_loss(
    pred: torch.Tensor,
    target: torch.Tensor,
    mu: torch.Tensor,
    logvar: torch.Tensor,
    layout: FrameLayout,
    cfg: LossConfig,
    beta: float,
) -> LossTerms:
    t = reconstruction_terms(pred, target, layout)
    recon = cfg.w_rot * t["rot"] + cfg.w_q * t["q"] + cfg.w_dq * t["dq"]
    kl = kl_divergence(mu, logvar)
    return LossTerms(total=recon + beta * kl, recon=recon, rot=t["rot"], q=t["q"], dq=t["dq"], kl=kl, beta=beta)
