"""Imitation of model-based (convex MPC) references: mimoc-go1, mimoc-mini_cheetah.

``-no_torque`` variants drop the torque-tracking term (an ablation). The reference datasets are in
``data/`` (``provenance.json`` says what made them).
"""

from legged_lab.registry import register
from tasks.mimoc.robots import go1, mini_cheetah

for _robot, _module in (("go1", go1), ("mini_cheetah", mini_cheetah)):
    register(f"mimoc-{_robot}", _module.env_cfg, _module.agent_cfg,
             description=f"imitation of convex-MPC trot references, {_robot}")
    register(f"mimoc-{_robot}-no_torque", _module.env_cfg_no_torque, _module.agent_cfg_no_torque,
             description=f"mimoc-{_robot} without the torque-tracking term (ablation)")
