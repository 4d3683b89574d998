"""Model-based reference controller for the quadrupeds (part 1 of MIMOC).

Convex MPC on single-rigid-body dynamics (``srbd``, ``mpc``) over a periodic contact schedule
(``gait``), Raibert footholds and swing trajectories (``swing``), combined into joint torques by
``controller``; ``rollout`` runs it closed loop in plain MuJoCo on the training model and logs the
reference states that ``dataset`` saves and serves. CLI: ``python -m tools.reference``.
"""
