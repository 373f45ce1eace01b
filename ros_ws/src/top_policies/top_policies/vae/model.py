"""The beta-VAE motion prior: 1D-convolutional encoder and mirrored decoder (torch).

Shapes (B batch, T = 2W+1 window frames, D = FrameLayout.dim, O = FrameLayout.out_dim):

    raw window (B, T, D) --preprocess--> normalised (B, T, D) --encode--> mu, logvar (B, latent)
    z (B, latent) --decode--> normalised output (B, T, O) --postprocess--> raw output (B, T, O)

Encoder: Conv1d(D, c0, k5, s1) then three Conv1d(k4, s2) halving the time axis, each followed
by LayerNorm over channels and ReLU; a linear layer maps the flattened features to mu and
log-variance. The decoder mirrors it: linear, three ConvTranspose1d(k4, s2) doubling the time
axis (output padding chosen so the lengths match the encoder's exactly), and a final
Conv1d(c0, O, k5) without normalisation.

The normalisation statistics are buffers of the model, so the exported graphs take and
return physical units (rad, rad/s) and the statistics travel with the weights.
"""

from __future__ import annotations

import torch
from torch import nn

from top_core.errors import ConfigError
from top_policies.vae.config import ModelConfig
from top_policies.vae.features import FrameLayout


def sixd_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) rotation by Gram-Schmidt (columns b1, b2, b1 x b2).

    Same convention as ``top_core.rotations.sixd_to_matrix``; eps keeps the gradient finite
    for a degenerate prediction early in training.
    """
    a1, a2 = d6[..., 0:3], d6[..., 3:6]
    b1 = a1 / a1.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    a2p = a2 - (b1 * a2).sum(dim=-1, keepdim=True) * b1
    b2 = a2p / a2p.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


class ChannelNorm(nn.Module):
    """LayerNorm over the channel axis of a (B, C, T) tensor, independently per time step."""

    def __init__(self, channels: int):
        super().__init__()
        self.norm = nn.LayerNorm(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.norm(x.transpose(1, 2)).transpose(1, 2)


def _lengths(frames: int) -> list[int]:
    """Time-axis lengths after each encoder conv (k5 s1 p2, then k4 s2 p1 three times)."""
    lengths = [frames]
    for _ in range(3):
        lengths.append(lengths[-1] // 2)
    if lengths[-1] < 1:
        raise ConfigError(f"a window of {frames} frames is too short for three stride-2 layers (W >= 4)")
    return lengths


class MotionVAE(nn.Module):
    def __init__(self, cfg: ModelConfig, num_joints: int = 15):
        super().__init__()
        self.cfg = cfg
        self.layout = FrameLayout(num_joints)
        self.window_half = cfg.window_half
        self.frames = 2 * cfg.window_half + 1
        self.latent_dim = cfg.latent_dim
        d_in, d_out = self.layout.dim, self.layout.out_dim
        c = list(cfg.channels)
        k0 = cfg.first_kernel
        self.lengths = _lengths(self.frames)
        flat = c[3] * self.lengths[3]

        enc = [nn.Conv1d(d_in, c[0], k0, 1, k0 // 2), ChannelNorm(c[0]), nn.ReLU()]
        for i in range(3):
            enc += [nn.Conv1d(c[i], c[i + 1], 4, 2, 1), ChannelNorm(c[i + 1]), nn.ReLU()]
        self.encoder = nn.Sequential(*enc)
        self.to_stats = nn.Linear(flat, 2 * cfg.latent_dim)

        self.from_latent = nn.Linear(cfg.latent_dim, flat)
        self.latent_norm = ChannelNorm(c[3])
        dec = []
        for i in (3, 2, 1):
            l_in, l_out = self.lengths[i], self.lengths[i - 1]
            pad = l_out - 2 * l_in  # ConvTranspose1d(k4, s2, p1) gives 2 L_in + output_padding
            dec += [nn.ConvTranspose1d(c[i], c[i - 1], 4, 2, 1, output_padding=pad), ChannelNorm(c[i - 1]), nn.ReLU()]
        dec += [nn.Conv1d(c[0], d_out, k0, 1, k0 // 2)]
        self.decoder = nn.Sequential(*dec)

        # Normalisation statistics of the input frame (orientation: mean 0, std 1, i.e. not normalised).
        self.register_buffer("mean", torch.zeros(d_in))
        self.register_buffer("std", torch.ones(d_in))

    # ------------------------------------------------------------ statistics
    def set_statistics(self, mean, std) -> None:
        mean = torch.as_tensor(mean, dtype=torch.float32).clone()
        std = torch.as_tensor(std, dtype=torch.float32).clone()
        o = self.layout.orientation
        mean[o], std[o] = 0.0, 1.0
        self.mean.copy_(mean)
        self.std.copy_(std)

    def _out_stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        lay = self.layout
        keep = torch.cat(
            [torch.arange(lay.orientation.start, lay.orientation.stop), torch.arange(lay.q.start, lay.dq.stop)]
        )
        return self.mean[keep], self.std[keep]

    # ------------------------------------------------------------ units
    def preprocess(self, window: torch.Tensor) -> torch.Tensor:
        """Raw (B, T, D) -> normalised (B, T, D), root made relative to the centre frame."""
        r = self.layout.root
        root = window[..., r] - window[:, self.window_half : self.window_half + 1, r]
        x = torch.cat([root, window[..., r.stop :]], dim=-1)
        return (x - self.mean) / self.std

    def targets(self, window: torch.Tensor) -> torch.Tensor:
        """Raw (B, T, D) window -> normalised (B, T, O) reconstruction target."""
        x = self.preprocess(window)
        lay = self.layout
        return torch.cat([x[..., lay.orientation], x[..., lay.q.start : lay.dq.stop]], dim=-1)

    def postprocess(self, out: torch.Tensor) -> torch.Tensor:
        """Normalised (B, T, O) decoder output -> raw units, orientation orthonormalised."""
        mean, std = self._out_stats()
        raw = out * std + mean
        o = self.layout.out_orientation
        rot = sixd_to_matrix(raw[..., o])
        d6 = torch.cat([rot[..., :, 0], rot[..., :, 1]], dim=-1)
        return torch.cat([d6, raw[..., o.stop :]], dim=-1)

    # ------------------------------------------------------------ network
    def encode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised (B, T, D) -> mu, logvar (B, latent)."""
        h = self.encoder(x.transpose(1, 2)).flatten(1)
        mu, logvar = self.to_stats(h).chunk(2, dim=-1)
        return mu, logvar

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """(B, latent) -> normalised (B, T, O)."""
        h = self.from_latent(z).view(z.shape[0], self.cfg.channels[3], self.lengths[3])
        h = torch.relu(self.latent_norm(h))
        return self.decoder(h).transpose(1, 2)

    def forward(self, window: torch.Tensor, sample: bool = True):
        """Raw (B, T, D) -> (normalised reconstruction (B, T, O), mu, logvar)."""
        mu, logvar = self.encode(self.preprocess(window))
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar) if sample else mu
        return self.decode(z), mu, logvar


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
