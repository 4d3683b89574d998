"""Common interface of the latent motion models (windows ``x`` are ``(batch, T, feature_dim)``, normalized)."""

from __future__ import annotations

import torch
from torch import nn

from .nets import WindowDecoder, WindowEncoder


class LatentModel(nn.Module):
    """Subclasses implement ``loss``, ``embed`` and ``reconstruct``; discrete ones also ``codes``.

    - ``loss(x, step, command=None) -> (loss, logs)``: training objective at optimizer step ``step``.
    - ``reconstruct(x) -> (B,T,D)``: deterministic encode-decode.
    - ``embed(x) -> (B,E)``: deterministic latent used for clustering plots/metrics.
    - ``codes(x) -> (B,n_slots) long`` or None: discrete code per slot (for perplexity/dead codes).
    - ``n_choices``: number of possible codes per slot (0 for continuous models).
    """

    n_choices = 0
    has_prior = False

    def __init__(self, T: int, D: int, enc_out: int, dec_in: int, cfg: dict):
        super().__init__()
        self.T, self.D, self.cfg = T, D, cfg
        kw = dict(hidden=cfg["hidden"], layers=cfg["layers"], arch=cfg["arch"])
        self.encoder = WindowEncoder(T, D, enc_out, **kw)
        self.decoder = WindowDecoder(T, D, dec_in, **kw)

    def codes(self, x: torch.Tensor) -> torch.Tensor | None:
        return None

    def on_step(self, step: int, x: torch.Tensor) -> dict:
        """Hook after each optimizer step (e.g. VQ dead-code restarts); returns logs."""
        return {}


def anneal(step: int, start: float, end: float, steps: int, kind: str = "linear") -> float:
    """Value going from ``start`` to ``end`` over ``steps`` (linear or exponential), constant after."""
    if steps <= 0:
        return end
    f = min(1.0, step / steps)
    if kind == "exp" and start > 0 and end > 0:
        return float(start * (end / start) ** f)
    return float(start + (end - start) * f)
