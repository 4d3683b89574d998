"""Latent-style locomotion: velocity tracking in a commanded latent motion style (latent-style-go1).

``latent-style-go1-amp`` adds an adversarial motion prior on the same data (``env_cfg.with_motion_prior``).
"""

from legged_lab.registry import register
from tasks.latent_style.robots import go1

register("latent-style-go1", go1.env_cfg, go1.agent_cfg,
         description="velocity tracking in a latent style code planned by a categorical VAE prior (MIMOC gaits), go1")
register("latent-style-go1-amp", go1.env_cfg_amp, go1.agent_cfg_amp,
         description="latent-style-go1 plus an adversarial motion prior (discriminator) on the style data, go1")
