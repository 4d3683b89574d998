"""Velocity-command tracking on flat ground: velocity-go1, -mini_cheetah, -spot, -g1."""

from legged_lab.registry import register
from tasks.velocity.robots import g1, go1, mini_cheetah, spot

for _robot, _module in (("go1", go1), ("mini_cheetah", mini_cheetah), ("spot", spot), ("g1", g1)):
    register(f"velocity-{_robot}", _module.env_cfg, _module.agent_cfg,
             description=f"velocity-command tracking on flat ground, {_robot}")
