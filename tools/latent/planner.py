"""Best-of-K planner over the categorical prior.

For each current state m_0 (B,D) [+ command (B,C)], draw K hard code samples from the prior, decode all
B*K of them in one batched forward pass (one prior call, one decoder call), and keep the plan whose decoded
first frame is closest (squared error, normalized units) to m_0.
"""

from __future__ import annotations

import torch

from .models.cvae import CategoricalVAE, gumbel_softmax


@torch.no_grad()
def plan(model: CategoricalVAE, m0: torch.Tensor, command: torch.Tensor | None = None, K: int = 16,
         tau: float | None = None, gen: torch.Generator | None = None, temperature: float = 1.0) -> dict[str, torch.Tensor]:
    """``temperature`` > 1 flattens the prior (logits / temperature) for more diverse samples.

    Returns ``plan`` (B,T,D) the chosen decoded windows, ``choice`` (B,) its index in 0..K-1,
    ``candidates`` (B,K,T,D), ``codes`` (B,K,n_codes) class ids, ``start_err`` (B,K) squared m_0 error."""
    B, D = m0.shape
    tau = model.cfg["tau_end"] if tau is None else tau
    m0k = m0.repeat_interleave(K, 0)  # (B*K,D), rows b*K..b*K+K-1 belong to state b
    cmdk = None if command is None else command.repeat_interleave(K, 0)
    code = gumbel_softmax(model.prior_logits(m0k, cmdk) / temperature, tau, True, gen)  # (B*K, n_codes, n_classes)
    cand = model.decode(code).view(B, K, model.T, D)
    start_err = (cand[:, :, 0] - m0[:, None]).pow(2).mean(-1)  # (B,K)
    choice = start_err.argmin(1)
    ar = torch.arange(B, device=m0.device)
    return {"plan": cand[ar, choice], "choice": choice, "candidates": cand,
            "codes": code.argmax(-1).view(B, K, -1), "start_err": start_err}
