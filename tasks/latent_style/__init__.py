"""Locomotion that tracks a latent style code: latent-style-go1."""
