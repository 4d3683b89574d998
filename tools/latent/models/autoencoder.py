"""Deterministic autoencoder: window -> ``latent_dim`` vector -> window, MSE reconstruction."""

from __future__ import annotations

import torch.nn.functional as F

from .base import LatentModel


class Autoencoder(LatentModel):
    def __init__(self, T, D, cfg):
        super().__init__(T, D, cfg["latent_dim"], cfg["latent_dim"], cfg)

    def embed(self, x):
        return self.encoder(x)

    def reconstruct(self, x):
        return self.decoder(self.encoder(x))

    def loss(self, x, step, command=None):
        rec = F.mse_loss(self.reconstruct(x), x)
        return rec, {"recon": rec.item()}
