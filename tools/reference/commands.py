"""Scripted velocity commands: axis sweeps over the robot's range, then random combinations.

A command is (vx, vy, yaw rate) in the body (heading) frame. The schedule is piecewise linear:
each target is held for ``hold`` s and reached by a ``ramp`` s linear ramp. Targets: stand, then
each axis to its maximum and its minimum alone (forward/backward, left/right, yaw left/right),
then uniform random combinations in the ranges (seeded), until the duration is covered.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class CommandRanges:
    vx: tuple[float, float] = (-0.6, 1.0)
    """Forward velocity, m/s."""
    vy: tuple[float, float] = (-0.4, 0.4)
    """Lateral velocity, m/s."""
    yaw_rate: tuple[float, float] = (-1.0, 1.0)
    """Yaw rate, rad/s."""

    def to_dict(self) -> dict:
        return {k: list(v) for k, v in asdict(self).items()}


# Ranges the reference controller tracks on each robot (measured, see the README of this tool).
ROBOT_RANGES = {
    "go1": CommandRanges(vx=(-0.6, 1.0), vy=(-0.4, 0.4), yaw_rate=(-1.0, 1.0)),
    "mini_cheetah": CommandRanges(vx=(-0.6, 1.0), vy=(-0.4, 0.4), yaw_rate=(-1.0, 1.0)),
}


class CommandSchedule:
    def __init__(self, ranges: CommandRanges, duration: float, hold: float = 2.0, ramp: float = 1.0, seed: int = 0,
                 sweep: bool = True, fixed: tuple[float, float, float] | None = None):
        self.ranges = ranges
        self.hold, self.ramp = hold, ramp
        if fixed is not None:
            self.targets = np.array([fixed], dtype=float)
            self.hold = duration + ramp
        else:
            targets = [(0.0, 0.0, 0.0)]
            if sweep:
                for axis, (lo, hi) in enumerate((ranges.vx, ranges.vy, ranges.yaw_rate)):
                    for v in (hi, lo):
                        c = [0.0, 0.0, 0.0]
                        c[axis] = v
                        targets.append(tuple(c))
                targets.append((0.0, 0.0, 0.0))
            rng = np.random.default_rng(seed)
            while len(targets) * (hold + ramp) < duration + hold + ramp:
                targets.append(tuple(rng.uniform(lo, hi) for lo, hi in (ranges.vx, ranges.vy, ranges.yaw_rate)))
            self.targets = np.array(targets, dtype=float)
        self.fixed = fixed is not None

    def __call__(self, t: float) -> np.ndarray:
        if self.fixed:
            return self.targets[0].copy()
        seg = self.hold + self.ramp
        k = int(t // seg)
        if k + 1 >= len(self.targets):
            return self.targets[-1].copy()
        tau = t - k * seg
        if tau < self.hold:
            return self.targets[k].copy()
        a = (tau - self.hold) / self.ramp
        return (1 - a) * self.targets[k] + a * self.targets[k + 1]
