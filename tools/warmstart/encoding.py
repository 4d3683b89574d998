"""A jump trajectory as one flat vector (the network's output) and back.

Layout: the fields ``FIELDS`` of ``tools.trajopt.heuristic.Trajectory`` flattened row-major one
after the other. The time steps and the contact flags are not in the vector: they are functions
of the command and the schedule (``heuristic.timing``), so decoding recomputes them exactly.
"""

from __future__ import annotations

import numpy as np

from tools.trajopt.command import JumpCommand
from tools.trajopt.heuristic import Trajectory, timing
from tools.trajopt.model import TrajoptModel
from tools.trajopt.schedule import Schedule

FIELDS = ("c", "v", "L", "rpy", "q", "f", "p", "qd")


class Layout:
    """Shapes and offsets of the fields for one schedule (N intervals, 12 joints)."""

    def __init__(self, schedule: Schedule, n_joints: int = 12):
        n = schedule.n_intervals
        self.schedule = schedule
        self.contact = schedule.contact()
        self.shapes = {"c": (3, n + 1), "v": (3, n + 1), "L": (3, n + 1), "rpy": (3, n + 1), "q": (n_joints, n + 1),
                       "f": (12, n), "p": (12, n + 1), "qd": (n_joints, n)}
        self.slices, k = {}, 0
        for name in FIELDS:
            size = int(np.prod(self.shapes[name]))
            self.slices[name] = slice(k, k + size)
            k += size
        self.size = k

    def encode(self, traj: Trajectory) -> np.ndarray:
        """Trajectory -> (size,) float64."""
        out = np.empty(self.size)
        for name in FIELDS:
            arr = getattr(traj, name)
            if arr.shape != self.shapes[name]:
                raise ValueError(f"encode: field {name} has shape {arr.shape}, expected {self.shapes[name]}")
            out[self.slices[name]] = arr.ravel()
        return out

    def decode(self, vec: np.ndarray, dt: np.ndarray) -> Trajectory:
        """(size,) vector and the command's (N,) time steps -> Trajectory (arrays are views of ``vec``)."""
        if vec.shape != (self.size,):
            raise ValueError(f"decode: vector of shape {vec.shape}, expected ({self.size},)")
        parts = {name: vec[self.slices[name]].reshape(self.shapes[name]) for name in FIELDS}
        return Trajectory(dt=dt, contact=self.contact, **parts)


def time_steps(model: TrajoptModel, cmd: JumpCommand, schedule: Schedule) -> np.ndarray:
    """(N,) time steps the optimizer uses for ``cmd``, s."""
    durations = timing(model, cmd, schedule)[0]
    return schedule.time_steps(durations)
