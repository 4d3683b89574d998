"""Imitation of optimized jumps: jump-mini_cheetah, jump-go1."""
