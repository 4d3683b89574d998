"""Periodic contact schedules and the gait phase clock.

A gait is a period, a duty factor (stance fraction of the cycle) and one phase offset per leg
(leg order FR, FL, RR, RL). Leg ``i`` is at phase ``φ_i = (t / period + offset_i) mod 1`` and is in
stance for ``φ_i < duty``, in swing for ``duty ≤ φ_i < 1`` (the swing progress is
``(φ_i - duty) / (1 - duty)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Gait:
    name: str
    period: float
    """Cycle time, s."""
    duty: float
    """Stance fraction of the cycle."""
    offsets: tuple[float, float, float, float]
    """Phase offset of each leg, FR, FL, RR, RL, in cycles."""

    @property
    def stance_time(self) -> float:
        return self.duty * self.period

    @property
    def swing_time(self) -> float:
        return (1.0 - self.duty) * self.period

    def phase(self, t: float) -> float:
        """Gait clock in [0, 1)."""
        return float((t / self.period) % 1.0)

    def leg_phase(self, t: float) -> np.ndarray:
        """(4,) per-leg phase in [0, 1)."""
        return (t / self.period + np.asarray(self.offsets)) % 1.0

    def contact(self, t: float) -> np.ndarray:
        """(4,) bool, scheduled stance."""
        return self.leg_phase(t) < self.duty

    def swing_progress(self, t: float) -> np.ndarray:
        """(4,) in [0, 1) for swing legs, 0 for stance legs."""
        ph = self.leg_phase(t)
        if self.duty >= 1.0:
            return np.zeros(4)
        return np.where(ph < self.duty, 0.0, (ph - self.duty) / (1.0 - self.duty))

    def horizon(self, t: float, dt: float, n: int) -> np.ndarray:
        """(n, 4) bool contact schedule at t, t + dt, ..., t + (n - 1) dt (each step's midpoint
        phase would shift the edges by dt/2; the start keeps the first step equal to now)."""
        return np.stack([self.contact(t + k * dt) for k in range(n)])


GAITS = {
    # Diagonal pairs (FR+RL, FL+RR) in phase.
    "trot": Gait("trot", period=0.36, duty=0.55, offsets=(0.0, 0.5, 0.5, 0.0)),
    # Lateral pairs (FR+RR, FL+RL) in phase.
    "pace": Gait("pace", period=0.32, duty=0.55, offsets=(0.0, 0.5, 0.0, 0.5)),
    # Front pair and rear pair in phase.
    # Duty 0.6: four-foot overlaps between the pairs. At duty 0.5 go1 (pitch inertia 0.39 kg·m²,
    # COM 0.19 m behind the front feet) pitches faster than the friction cone can stop and falls.
    "bound": Gait("bound", period=0.24, duty=0.6, offsets=(0.0, 0.0, 0.5, 0.5)),
    # All legs in stance.
    "stand": Gait("stand", period=1.0, duty=1.0, offsets=(0.0, 0.0, 0.0, 0.0)),
}


def get_gait(name: str, period: float | None = None, duty: float | None = None) -> Gait:
    if name not in GAITS:
        raise ValueError(f"gait: expected one of {sorted(GAITS)}, got {name!r}")
    g = GAITS[name]
    return Gait(g.name, period if period is not None else g.period, duty if duty is not None else g.duty, g.offsets)
