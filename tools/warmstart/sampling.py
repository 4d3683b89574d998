"""Uniform sampling of valid jump commands (``tools.trajopt.command.RANGES``), one seed per command."""

from __future__ import annotations

import numpy as np

from tools.trajopt.command import RANGES, JumpCommand

NAMES = tuple(RANGES)
MAX_TRIES = 1000


def command_for_seed(seed: int, obstacle_fraction: float = 0.5, min_height: float = 0.0) -> JumpCommand:
    """The command of ``seed``: uniform in the ranges, rejection-sampled to a valid command.

    ``obstacle_fraction`` of the seeds have an obstacle (height uniform in its range but above
    1 cm, and above ``min_height``: training data aimed at the high obstacles, never the benchmark's
    commands); the rest have none (height 0): a flat-ground jump is a command of its own, not a
    zero-probability corner of the height range.
    """
    rng = np.random.default_rng([seed, 7919])
    for _ in range(MAX_TRIES):
        v = {k: float(rng.uniform(lo, hi)) for k, (lo, hi, _, _) in RANGES.items()}
        if rng.uniform() >= obstacle_fraction:
            v["height"] = 0.0
        else:
            v["height"] = float(rng.uniform(max(0.01, RANGES["height"][0], min_height), RANGES["height"][1]))
        try:
            return JumpCommand(**v).validate()
        except ValueError:
            continue
    raise RuntimeError(f"command_for_seed({seed}): no valid command in {MAX_TRIES} draws; check command.RANGES")


def as_array(cmd: JumpCommand) -> np.ndarray:
    """(5,) float64 in ``NAMES`` order."""
    return np.array([getattr(cmd, k) for k in NAMES], dtype=np.float64)


def from_array(x) -> JumpCommand:
    return JumpCommand(**{k: float(v) for k, v in zip(NAMES, x)})
