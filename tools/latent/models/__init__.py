"""Latent motion models; ``build_model(cfg, T, D, command_dim)`` picks one by ``cfg["model"]``."""

from __future__ import annotations

from .autoencoder import Autoencoder
from .base import LatentModel
from .cvae import CategoricalVAE, gumbel_softmax
from .vae import VAE
from .vqvae import VQVAE

MODELS = {"ae": Autoencoder, "vae": VAE, "vqvae": VQVAE, "cvae": CategoricalVAE, "cvae_prior": CategoricalVAE}


def build_model(cfg: dict, T: int, D: int, command_dim: int = 0) -> LatentModel:
    name = cfg["model"]
    if name not in MODELS:
        raise ValueError(f"model: expected one of {sorted(MODELS)}, got {name!r}")
    if MODELS[name] is CategoricalVAE:
        return CategoricalVAE(T, D, cfg, command_dim)
    return MODELS[name](T, D, cfg)


__all__ = ["MODELS", "build_model", "LatentModel", "Autoencoder", "VAE", "VQVAE", "CategoricalVAE", "gumbel_softmax"]
