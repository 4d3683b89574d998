"""jump-go1: Unitree Go1 imitating the verified jumps of ``tasks/jumping/data/go1_jumps.npz``."""

from assets import go1
from tasks.jumping.env_cfg import jump_agent_cfg, jump_env_cfg

LIBRARY = "tasks/jumping/data/go1_jumps.npz"


def env_cfg():
    # 12.7 kg robot: -0.6 .. +1.2 kg on the trunk
    return jump_env_cfg(go1.make(), LIBRARY, added_mass_kg=(-0.6, 1.2))


def agent_cfg():
    return jump_agent_cfg("jump-go1")
