"""Per-robot configs of latent-style locomotion."""
