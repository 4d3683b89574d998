"""Latent motion models for legged_lab: motion-window datasets, AE / VAE / VQ-VAE / categorical VAE with a
co-trained categorical prior, a best-of-K planner, training and evaluation (``python -m tools.latent``)."""
