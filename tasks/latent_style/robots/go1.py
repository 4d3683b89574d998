"""latent-style-go1: Unitree Go1, style model trained on go1 MIMOC trot / pace / bound data.

Velocity ranges are those the reference generator swept (``tools/reference/commands.py``), so the
planner's prior is asked only about commands it saw with every gait.
"""

from assets import go1
from tasks.latent_style.command import LatentStyleCommandCfg
from tasks.latent_style.env_cfg import latent_style_agent_cfg, latent_style_env_cfg, with_motion_prior


def env_cfg():
    commands = LatentStyleCommandCfg(lin_vel_x=(-0.6, 1.0), lin_vel_y=(-0.4, 0.4), ang_vel_z=(-1.0, 1.0),
                                     standing_fraction=0.0, start_from_data=0.5)
    return latent_style_env_cfg(go1.make(), commands)


def agent_cfg():
    return latent_style_agent_cfg("latent-style-go1")


def env_cfg_amp():
    return with_motion_prior(env_cfg())


def agent_cfg_amp():
    return latent_style_agent_cfg("latent-style-go1-amp")
