"""Imitation of optimized jumps: jump-mini_cheetah, jump-go1 (see ``tasks.jumping.env_cfg``)."""

from legged_lab.registry import register
from tasks.jumping.robots import go1, mini_cheetah

for _robot, _module in (("go1", go1), ("mini_cheetah", mini_cheetah)):
    register(f"jump-{_robot}", _module.env_cfg, _module.agent_cfg,
             description=f"imitation of optimized, simulation-verified jumps over an obstacle, {_robot}")
