"""velocity-go1: Unitree Go1 with the baseline settings."""

from assets import go1
from tasks.velocity.env_cfg import velocity_agent_cfg, velocity_env_cfg


def env_cfg():
    return velocity_env_cfg(go1.make())


def agent_cfg():
    return velocity_agent_cfg("velocity-go1")
