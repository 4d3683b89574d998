"""Contact schedule and node timing of a jump.

Phases, in order: ``push`` (all four feet on the ground, accelerating), ``takeoff`` (front feet
off, hind feet pushing: "rear-last"; skipped with ``rear_last=False``), ``flight`` (no contact),
``landing`` (all four feet on the ground, decelerating to rest). The node count of each phase is
fixed, so one transcription serves every command; the phase durations (hence the per-interval time
steps) are set from the command by ``tools.trajopt.heuristic``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FEET = ("FR", "FL", "RR", "RL")
FRONT = np.array([True, True, False, False])


@dataclass(frozen=True)
class Schedule:
    n_push: int = 5
    n_takeoff: int = 2
    n_flight: int = 7
    n_landing: int = 4
    rear_last: bool = False  # the rear-last phase's hind-only push lost contact early in the rollouts

    @property
    def phases(self) -> list[tuple[str, int]]:
        p = [("push", self.n_push)]
        if self.rear_last:
            p.append(("takeoff", self.n_takeoff))
        p += [("flight", self.n_flight), ("landing", self.n_landing)]
        return p

    @property
    def n_intervals(self) -> int:
        return sum(n for _, n in self.phases)

    def contact(self) -> np.ndarray:
        """(N + 1, 4) bool: foot i touches the ground at node k (interval k for k < N)."""
        rows = []
        for name, n in self.phases:
            row = {"push": np.ones(4, bool), "takeoff": ~FRONT, "flight": np.zeros(4, bool), "landing": np.ones(4, bool)}[name]
            rows += [row] * n
        rows.append(rows[-1])
        return np.array(rows)

    def phase_index(self) -> np.ndarray:
        """(N,) index into ``phases`` of each interval."""
        return np.concatenate([np.full(n, i) for i, (_, n) in enumerate(self.phases)])

    def time_steps(self, durations: dict[str, float]) -> np.ndarray:
        """(N,) time step of each interval from the phase durations, s."""
        return np.concatenate([np.full(n, durations[name] / n) for name, n in self.phases])

    def first_node(self, phase: str) -> int:
        k = 0
        for name, n in self.phases:
            if name == phase:
                return k
            k += n
        raise KeyError(phase)
