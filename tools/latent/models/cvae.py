"""Categorical VAE with a co-trained categorical prior.

Encoder: whole window (B,T,D) -> logits (B, n_codes, n_classes). Training samples are Gumbel-softmax
relaxations at temperature tau(step), annealed exponentially from ``tau_start`` to ``tau_end`` over
``tau_anneal_steps`` (straight-through hard one-hot in the forward pass when ``hard=True``); at inference
the code is the argmax one-hot. The decoder reads the flattened (B, n_codes*n_classes) code.

Prior: current state m_0 = x[:, 0] (B,D), plus an optional command (B,C) -> logits of the same shape,
sampled the same way. Loss = MSE reconstruction + prior_weight * MSE(encoder sample, prior sample)
(+ optional ``entropy_weight`` * KL(q || uniform) to discourage collapse; 0 by default).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from .base import LatentModel, anneal
from .nets import mlp


def one_hot(index: torch.Tensor, n: int, like: torch.Tensor | None = None) -> torch.Tensor:
    """(...,) class ids -> (..., n) one-hots, by comparison with arange (no value checks, so no host
    sync: usable inside a captured CUDA graph), in ``like``'s dtype (float32 by default)."""
    out = index[..., None] == torch.arange(n, device=index.device)
    return out.to(like.dtype if like is not None else torch.float32)


def gumbel_softmax(logits: torch.Tensor, tau: float, hard: bool = True, gen: torch.Generator | None = None) -> torch.Tensor:
    """Gumbel-softmax over the last dim; ``hard`` returns straight-through one-hots (value one-hot, soft gradient)."""
    u = torch.rand(logits.shape, generator=gen, device=logits.device, dtype=logits.dtype) if gen is not None \
        else torch.rand_like(logits)
    g = -torch.log(-torch.log(u.clamp(1e-10, 1.0 - 1e-7)))
    y = F.softmax((logits + g) / tau, -1)
    if not hard:
        return y
    y_hard = one_hot(y.argmax(-1), logits.shape[-1], y)
    return y_hard + y - y.detach()


class CategoricalVAE(LatentModel):
    has_prior = True

    def __init__(self, T, D, cfg, command_dim: int = 0):
        self.n_codes, self.n_classes = cfg["n_codes"], cfg["n_classes"]
        k = self.n_codes * self.n_classes
        super().__init__(T, D, k, k, cfg)
        self.n_choices = self.n_classes
        self.command_dim = command_dim
        self.prior_net = mlp(D + command_dim, cfg["hidden"], k, cfg["layers"])

    def tau(self, step: int) -> float:
        return anneal(step, self.cfg["tau_start"], self.cfg["tau_end"], self.cfg["tau_anneal_steps"], "exp")

    def enc_logits(self, x):
        return self.encoder(x).view(-1, self.n_codes, self.n_classes)

    def prior_logits(self, m0, command=None):
        """m0 (B,D) [+ command (B,C)] -> logits (B, n_codes, n_classes)."""
        inp = m0 if self.command_dim == 0 else torch.cat([m0, command], -1)
        return self.prior_net(inp).view(-1, self.n_codes, self.n_classes)

    def one_hot(self, logits):
        return one_hot(logits.argmax(-1), self.n_classes, logits)

    def decode(self, code):  # (B, n_codes, n_classes) -> (B,T,D)
        return self.decoder(code.flatten(1))

    def codes(self, x):
        return self.enc_logits(x).argmax(-1)

    def embed(self, x):
        return self.one_hot(self.enc_logits(x)).flatten(1)

    def reconstruct(self, x):
        return self.decode(self.one_hot(self.enc_logits(x)))

    def sample_prior(self, m0, command=None, tau: float | None = None, gen=None):
        """One hard code sample per row from the prior (B, n_codes, n_classes)."""
        tau = self.cfg["tau_end"] if tau is None else tau
        return gumbel_softmax(self.prior_logits(m0, command), tau, True, gen)

    def loss(self, x, step, command=None):
        tau, hard = self.tau(step), self.cfg["hard"]
        q_logits = self.enc_logits(x)
        z_q = gumbel_softmax(q_logits, tau, hard)
        rec = F.mse_loss(self.decode(z_q), x)
        z_p = gumbel_softmax(self.prior_logits(x[:, 0], command), tau, hard)
        prior = F.mse_loss(z_p, z_q)
        loss = rec + self.cfg["prior_weight"] * prior
        logs = {"recon": rec.item(), "prior_mse": prior.item(), "tau": tau}
        if self.cfg["entropy_weight"] > 0:
            logq = F.log_softmax(q_logits, -1)
            kl_u = (logq.exp() * (logq + math.log(self.n_classes))).sum(-1).mean()
            loss = loss + self.cfg["entropy_weight"] * kl_u
            logs["kl_uniform"] = kl_u.item()
        return loss, logs
