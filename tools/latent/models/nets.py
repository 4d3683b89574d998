"""Window encoders/decoders shared by the latent models.

Shapes: windows are ``(batch, T, feature_dim)``; ``arch="mlp"`` flattens them to ``(batch, T*feature_dim)``,
``arch="conv"`` runs 1D convolutions over time (channels = feature_dim) before a linear head.
Encoders map a window to ``(batch, out_dim)``; decoders map ``(batch, in_dim)`` back to ``(batch, T, feature_dim)``.
"""

from __future__ import annotations

import torch
from torch import nn


def mlp(in_dim: int, hidden: int, out_dim: int, layers: int = 2) -> nn.Sequential:
    mods, d = [], in_dim
    for _ in range(layers):
        mods += [nn.Linear(d, hidden), nn.ELU()]
        d = hidden
    mods.append(nn.Linear(d, out_dim))
    return nn.Sequential(*mods)


class WindowEncoder(nn.Module):
    def __init__(self, T: int, D: int, out_dim: int, hidden: int = 256, layers: int = 2, arch: str = "mlp"):
        super().__init__()
        self.arch = arch
        if arch == "mlp":
            self.net = mlp(T * D, hidden, out_dim, layers)
        elif arch == "conv":
            ch = max(32, hidden // 4)
            self.conv = nn.Sequential(nn.Conv1d(D, ch, 5, padding=2), nn.ELU(), nn.Conv1d(ch, ch, 5, padding=2, stride=2), nn.ELU())
            self.net = mlp(ch * ((T + 1) // 2), hidden, out_dim, max(1, layers - 1))
        else:
            raise ValueError(f"arch: expected 'mlp' or 'conv', got {arch!r}")

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B,T,D) -> (B,out_dim)
        if self.arch == "conv":
            return self.net(self.conv(x.transpose(1, 2)).flatten(1))
        return self.net(x.flatten(1))


class WindowDecoder(nn.Module):
    def __init__(self, T: int, D: int, in_dim: int, hidden: int = 256, layers: int = 2, arch: str = "mlp"):
        super().__init__()
        self.T, self.D, self.arch = T, D, arch
        if arch == "mlp":
            self.net = mlp(in_dim, hidden, T * D, layers)
        elif arch == "conv":
            ch = max(32, hidden // 4)
            self.net = mlp(in_dim, hidden, ch * T, max(1, layers - 1))
            self.conv = nn.Sequential(nn.ELU(), nn.Conv1d(ch, ch, 5, padding=2), nn.ELU(), nn.Conv1d(ch, D, 5, padding=2))
            self.ch = ch
        else:
            raise ValueError(f"arch: expected 'mlp' or 'conv', got {arch!r}")

    def forward(self, z: torch.Tensor) -> torch.Tensor:  # (B,in_dim) -> (B,T,D)
        if self.arch == "conv":
            return self.conv(self.net(z).view(-1, self.ch, self.T)).transpose(1, 2)
        return self.net(z).view(-1, self.T, self.D)
