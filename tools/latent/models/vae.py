"""VAE: Gaussian posterior q(z|x) = N(mu, diag sigma^2), reparameterized samples, KL to N(0, I).

Loss = MSE reconstruction + beta(step) * KL (mean over batch, summed over latent dims, divided by the
number of reconstructed values so beta is on the scale of the per-element MSE). ``beta`` anneals linearly
from ``beta_start`` to ``beta`` over ``beta_anneal_steps``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .base import LatentModel, anneal


class VAE(LatentModel):
    def __init__(self, T, D, cfg):
        super().__init__(T, D, 2 * cfg["latent_dim"], cfg["latent_dim"], cfg)

    def posterior(self, x):
        mu, logvar = self.encoder(x).chunk(2, -1)
        return mu, logvar.clamp(-10, 10)

    def embed(self, x):
        return self.posterior(x)[0]

    def reconstruct(self, x):
        return self.decoder(self.embed(x))

    def beta(self, step):
        return anneal(step, self.cfg["beta_start"], self.cfg["beta"], self.cfg["beta_anneal_steps"])

    def loss(self, x, step, command=None):
        mu, logvar = self.posterior(x)
        z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        rec = F.mse_loss(self.decoder(z), x)
        kl = (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(-1)).mean() / (self.T * self.D)
        b = self.beta(step)
        return rec + b * kl, {"recon": rec.item(), "kl": kl.item(), "beta": b}
