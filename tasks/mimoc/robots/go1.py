"""mimoc-go1: Unitree Go1 imitating the convex-MPC trot of ``tasks/mimoc/data/go1_trot``."""

from assets import go1
from tasks.mimoc.env_cfg import mimoc_agent_cfg, mimoc_env_cfg
from tasks.mimoc.reference import DATA_DIR, gait_period_s

# A compact copy of a 90 s tools.reference trot; tasks/mimoc/data/provenance.json says how it was made.
DATASETS = [str(DATA_DIR / "go1_trot")]


def env_cfg(torque_term: bool = True):
    # Go1 weighs 12.74 kg; -0.5 .. +1.5 kg on the trunk as in velocity-go1.
    return mimoc_env_cfg(go1.make(), DATASETS, gait_period_s(DATASETS), added_mass_kg=(-0.5, 1.5), torque_term=torque_term)


def env_cfg_no_torque():
    return env_cfg(torque_term=False)


def agent_cfg():
    return mimoc_agent_cfg("mimoc-go1")


def agent_cfg_no_torque():
    return mimoc_agent_cfg("mimoc-go1-no_torque")
