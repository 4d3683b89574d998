"""jump-mini_cheetah: MIT Mini Cheetah imitating the verified jumps of ``tasks/jumping/data/mini_cheetah_jumps.npz``."""

from assets import mini_cheetah
from tasks.jumping.env_cfg import jump_agent_cfg, jump_env_cfg

LIBRARY = "tasks/jumping/data/mini_cheetah_jumps.npz"


def env_cfg():
    # 9 kg robot: -0.4 .. +0.8 kg on the trunk
    return jump_env_cfg(mini_cheetah.make(), LIBRARY, added_mass_kg=(-0.4, 0.8))


def agent_cfg():
    return jump_agent_cfg("jump-mini_cheetah")
