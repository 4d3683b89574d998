"""Reusable MDP terms: plain functions of ``(env, **params)``."""

from legged_lab.mdp import commands, events, observations, rewards, terminations

__all__ = ["commands", "events", "observations", "rewards", "terminations"]
