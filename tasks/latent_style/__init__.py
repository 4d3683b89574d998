"""Latent-style locomotion: velocity tracking in a commanded latent motion style (latent-style-go1)."""

from legged_lab.registry import register
from tasks.latent_style.robots import go1

register("latent-style-go1", go1.env_cfg, go1.agent_cfg,
         description="velocity tracking in a latent style code planned by a categorical VAE prior (MIMOC gaits), go1")
