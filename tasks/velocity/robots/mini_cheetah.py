"""velocity-mini_cheetah: MIT Mini Cheetah (corrected model) with the baseline settings."""

from assets import mini_cheetah
from tasks.velocity.env_cfg import velocity_agent_cfg, velocity_env_cfg


def env_cfg():
    return velocity_env_cfg(mini_cheetah.make())


def agent_cfg():
    return velocity_agent_cfg("velocity-mini_cheetah")
