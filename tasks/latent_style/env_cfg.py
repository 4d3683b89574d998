"""Latent-style locomotion: track a velocity command in the style a latent motion code commands.

The style comes from data, not from reward terms: ``LatentStyleCommand`` holds a style code per world
(from the best-of-K planner of a categorical VAE + prior trained on MIMOC multi-gait data, or from a
gait's code library), and the policy earns the style reward when the model's encoder, run on the
policy's own last T steps, gives that code and those steps look like what the decoder makes of it. The rest is velocity tracking and regularization that
favours no gait: torque, joint acceleration, action rate, joint limits, no knee or trunk contact. There
is no foot-air-time, gait-clock or orientation term; the style reward counts only the feet that lift
and land within its window, which every gait of the data does and standing still does not. A share
of the episodes (``commands.start_from_data``) starts in a frame of the style data of the commanded
gait (``start_states.py``), so that the policy sees stepping states before it has learned to step.

Per-robot files in ``robots/`` take this config and change what their robot needs.
"""

from __future__ import annotations

from legged_lab.agent import AgentCfg, PpoCfg
from legged_lab.envs.cfg import (
    EnvCfg,
    EventTermCfg,
    ObsTermCfg,
    RewardTermCfg,
)
from legged_lab.mdp import observations as obs
from legged_lab.mdp import rewards
from legged_lab.mdp.motion_prior import motion_prior_reward
from legged_lab.robots import RobotCfg
from legged_lab.sim.scene import SceneCfg
from tasks.latent_style import mdp
from tasks.latent_style.command import LatentStyleCommand, LatentStyleCommandCfg
from tasks.latent_style.start_states import reset_to_style_data
from tasks.velocity.env_cfg import locomotion_events, locomotion_terminations, policy_observations


def with_motion_prior(cfg: EnvCfg, weight: float = 2.0) -> EnvCfg:
    """``cfg`` plus an adversarial motion prior on the style data (``legged_lab.mdp.motion_prior``): a
    discriminator, trained beside the policy, pays steps that look like any gait of the data. The style
    reward picks which gait; the prior rules out motion no gait of the data has (a shuffle, a crouch),
    which the encoder alone cannot: it pays standing still and a shuffle as much as the data."""
    cfg.commands.motion_prior.enabled = True
    cfg.rewards["motion_prior"] = RewardTermCfg(motion_prior_reward, weight=weight)
    return cfg


def latent_style_env_cfg(robot: RobotCfg, commands: LatentStyleCommandCfg) -> EnvCfg:
    policy = policy_observations(noise=True)
    policy.terms["style_code"] = ObsTermCfg(mdp.style_code)
    critic = policy_observations(noise=False)
    critic.terms["style_code"] = ObsTermCfg(mdp.style_code)
    critic.terms["base_height"] = ObsTermCfg(obs.base_height)
    critic.terms["feet_contact"] = ObsTermCfg(obs.feet_contact)
    critic.terms["own_style"] = ObsTermCfg(mdp.own_style_probs)
    critic.terms["style_window_filled"] = ObsTermCfg(mdp.style_window_filled)
    events = locomotion_events()
    # After reset_base and reset_joints: it keeps their heading and overrides the rest where it applies.
    events["reset_to_data"] = EventTermCfg(reset_to_style_data, mode="reset")
    return EnvCfg(
        num_envs=4096,
        robot=robot,
        # 250 Hz physics, 50 Hz policy: the rate the MIMOC data is resampled to for the style model.
        scene=SceneCfg(timestep=0.004),
        decimation=5,
        episode_length_s=20.0,
        commands=commands,
        command_class=LatentStyleCommand,
        observations={"policy": policy, "critic": critic},
        rewards={
            # The best code of the commanded cluster (a held code cannot follow a gait's phase), gated by
            # stepping: the encoder pays standing still more than bounding (see mdp.style_agreement).
            # Times the window's closeness to the cluster's decoded motion: without it a policy can have
            # the encoder agree 0.87-0.93 while crouched, far from every decoded window.
            "style": RewardTermCfg(mdp.style_cluster_agreement, weight=4.0,
                                   params={"stepping_gate": True, "motion_scale": 2.0}),
            "track_lin_vel_xy": RewardTermCfg(rewards.track_lin_vel_xy_exp, weight=1.5, params={"std": 0.5}),
            "track_ang_vel_z": RewardTermCfg(rewards.track_ang_vel_z_exp, weight=0.75, params={"std": 0.5}),
            "joint_torques": RewardTermCfg(rewards.joint_torques_l2, weight=-2.0e-4),
            "joint_acc": RewardTermCfg(rewards.joint_acc_l2, weight=-2.5e-7),
            "action_rate": RewardTermCfg(rewards.action_rate_l2, weight=-0.01),
            "joint_pos_limits": RewardTermCfg(rewards.joint_pos_limits, weight=-10.0),
            "undesired_contacts": RewardTermCfg(rewards.undesired_contacts, weight=-1.0),
        },
        terminations=locomotion_terminations(),
        events=events,
    )


def latent_style_agent_cfg(experiment_name: str) -> AgentCfg:
    # Under rsl-rl's defaults (std 1.0, entropy 0.01, no ceiling) the action std grows all run (to
    # 1.84-1.93 in 4096-world GPU trainings), while a third of the episodes end on a knee or trunk
    # contact and velocity tracking suffers. Starting lower (0.5) learns the style reward several times
    # slower (random stepping passes the stepping gate), so the std starts at 1.0 and may fall but not
    # rise past it, and the entropy bonus is halved.
    return AgentCfg(max_iterations=1500, num_steps_per_env=24, save_interval=50, experiment_name=experiment_name,
                    init_noise_std=1.0, max_noise_std=1.0, algorithm=PpoCfg(entropy_coef=0.005))
