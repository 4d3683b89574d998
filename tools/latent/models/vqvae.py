"""VQ-VAE: the encoder emits ``n_tokens`` vectors of ``code_dim``; each snaps to its nearest code of a learned
codebook (``n_embed`` codes). Straight-through gradients (z_q = z_e + sg(e - z_e)) carry the reconstruction
gradient to the encoder. Encoder tokens are layer-normalized (no affine) so their scale cannot drift away
from the codebook's, which otherwise makes the codebook/commitment terms grow during training.

Loss = MSE reconstruction + ||sg(z_e) - e||^2 (codebook) + vq_beta * ||z_e - sg(e)||^2 (commitment).
Dead-code restarts: usage is counted between restarts; every ``restart_every`` steps, codes used fewer than
``restart_min_uses`` times are re-initialized to random encoder outputs of the current batch.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .base import LatentModel


class VQVAE(LatentModel):
    def __init__(self, T, D, cfg):
        self.n_tokens, self.code_dim = cfg["n_tokens"], cfg["code_dim"]
        super().__init__(T, D, self.n_tokens * self.code_dim, self.n_tokens * self.code_dim, cfg)
        self.n_choices = cfg["n_embed"]
        self.codebook = nn.Embedding(self.n_choices, self.code_dim)
        nn.init.normal_(self.codebook.weight)  # same scale as the layer-normalized encoder tokens
        self.register_buffer("usage", torch.zeros(self.n_choices))

    def encode(self, x):  # (B,T,D) -> (B,n_tokens,code_dim), each token layer-normalized (bounded scale)
        return F.layer_norm(self.encoder(x).view(-1, self.n_tokens, self.code_dim), (self.code_dim,))

    def quantize(self, z_e):
        """-> (z_q straight-through (B,n,c), codes (B,n), e = codebook vectors (B,n,c))."""
        flat = z_e.reshape(-1, self.code_dim)
        w = self.codebook.weight
        d = flat.pow(2).sum(1, keepdim=True) - 2 * flat @ w.t() + w.pow(2).sum(1)[None]
        idx = d.argmin(1)
        e = self.codebook(idx).view_as(z_e)
        return z_e + (e - z_e).detach(), idx.view(z_e.shape[:-1]), e

    def codes(self, x):
        return self.quantize(self.encode(x))[1]

    def embed(self, x):
        return self.quantize(self.encode(x))[0].flatten(1)

    def reconstruct(self, x):
        return self.decoder(self.embed(x))

    def loss(self, x, step, command=None):
        z_e = self.encode(x)
        z_q, idx, e = self.quantize(z_e)
        rec = F.mse_loss(self.decoder(z_q.flatten(1)), x)
        cb = F.mse_loss(e, z_e.detach())
        commit = F.mse_loss(z_e, e.detach())
        if self.training:
            self.usage += torch.bincount(idx.flatten(), minlength=self.n_choices).to(self.usage)
        return rec + cb + self.cfg["vq_beta"] * commit, {"recon": rec.item(), "codebook": cb.item(), "commit": commit.item()}

    @torch.no_grad()
    def restart_dead_codes(self, z_e: torch.Tensor, min_uses: float | None = None) -> int:
        """Re-seed codes used fewer than ``min_uses`` times since the last restart with random rows of
        ``z_e`` (any shape ending in code_dim); resets the usage counts. Returns how many were restarted."""
        min_uses = self.cfg["restart_min_uses"] if min_uses is None else min_uses
        dead = torch.nonzero(self.usage < min_uses).flatten()
        if len(dead):
            flat = z_e.reshape(-1, self.code_dim)
            pick = torch.randint(len(flat), (len(dead),), device=flat.device)
            noise = 0.01 * flat.std() * torch.randn(len(dead), self.code_dim, device=flat.device)
            self.codebook.weight[dead] = flat[pick] + noise
        self.usage.zero_()
        return len(dead)

    def on_step(self, step, x):
        every = self.cfg["restart_every"]
        if every > 0 and step > 0 and step % every == 0:
            with torch.no_grad():
                return {"restarted": float(self.restart_dead_codes(self.encode(x)))}
        return {}
