"""mimoc-mini_cheetah: MIT Mini Cheetah imitating the convex-MPC trot of
``tasks/mimoc/data/mini_cheetah_trot`` (see ``tasks/mimoc/data/provenance.json``)."""

from assets import mini_cheetah
from tasks.mimoc.env_cfg import mimoc_agent_cfg, mimoc_env_cfg
from tasks.mimoc.reference import DATA_DIR, gait_period_s

DATASETS = [str(DATA_DIR / "mini_cheetah_trot")]


def env_cfg(torque_term: bool = True):
    # 9 kg robot: -0.4 .. +1.0 kg on the trunk (the same share of its mass as go1's range).
    return mimoc_env_cfg(mini_cheetah.make(), DATASETS, gait_period_s(DATASETS), added_mass_kg=(-0.4, 1.0), torque_term=torque_term)


def env_cfg_no_torque():
    return env_cfg(torque_term=False)


def agent_cfg():
    return mimoc_agent_cfg("mimoc-mini_cheetah")


def agent_cfg_no_torque():
    return mimoc_agent_cfg("mimoc-mini_cheetah-no_torque")
