"""velocity-g1: Unitree G1 humanoid. Biped: slower lateral commands, a taller upright limit."""

from assets import g1
from legged_lab.envs.cfg import RewardTermCfg, TerminationTermCfg
from legged_lab.mdp import rewards, terminations
from tasks.velocity.env_cfg import velocity_agent_cfg, velocity_env_cfg


def env_cfg():
    cfg = velocity_env_cfg(g1.make())
    cfg.commands.lin_vel_y = (-0.3, 0.3)
    cfg.rewards["feet_air_time"].params["threshold_s"] = 0.4
    cfg.rewards["joint_torques"].weight = -1.0e-5
    cfg.rewards["base_height"] = RewardTermCfg(rewards.base_height_l2, weight=-10.0,
                                               params={"target_height": cfg.robot.init_base_height})
    cfg.terminations["base_height"] = TerminationTermCfg(terminations.base_height_below, params={"min_height": 0.4})
    cfg.terminations["bad_orientation"].params["limit_angle"] = 0.8
    return cfg


def agent_cfg():
    return velocity_agent_cfg("velocity-g1")
