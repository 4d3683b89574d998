"""velocity-spot: Boston Dynamics Spot. About 33 kg, so pushes and added mass scale up."""

from assets import spot
from tasks.velocity.env_cfg import velocity_agent_cfg, velocity_env_cfg


def env_cfg():
    cfg = velocity_env_cfg(spot.make())
    cfg.events["base_mass"].params["added_mass_range"] = (-2.0, 5.0)
    cfg.rewards["joint_torques"].weight = -2.0e-5  # torques are ~5x Go1's
    return cfg


def agent_cfg():
    return velocity_agent_cfg("velocity-spot")
