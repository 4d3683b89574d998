"""Imitation of model-based (convex MPC) references: mimoc-go1, mimoc-mini_cheetah."""
