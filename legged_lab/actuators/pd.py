"""The joint PD law of the motor drivers, the one implementation that training (``JointActuator``),
calibration, sim2sim (``experiments/mimoc/sim2sim.py``) and the jump rollout check
(``tools/trajopt/simulate.py``) run.

Written with arithmetic operators only, so it takes torch tensors (training, on any device, inside
a captured graph) and numpy arrays (the plain-MuJoCo loops) alike and gives the same IEEE result
as the expression written out in either library. This module imports neither.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Union

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np
    import torch

Array = Union["torch.Tensor", "np.ndarray"]


def pd_torque(q_target: Array, q: Array, qd: Array, kp: Array | float, kd: Array | float,
              qd_target: Array | float = 0.0, tau_ff: Array | float = 0.0) -> Array:
    """``tau = kp * (q_target - q) + kd * (qd_target - qd) + tau_ff``, N·m.

    Tensors or arrays broadcast to (num_worlds, num_joints) or (num_joints,); q in rad, qd in rad/s,
    kp in N·m/rad, kd in N·m·s/rad.
    """
    return kp * (q_target - q) + kd * (qd_target - qd) + tau_ff
