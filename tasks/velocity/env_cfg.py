"""Velocity-command tracking on flat ground (legged_gym's baseline), for any legged robot.

Per-robot files in ``robots/`` take this config and change what their robot needs.
"""

from __future__ import annotations

from legged_lab.agent import AgentCfg
from legged_lab.envs.cfg import (
    EnvCfg,
    EventTermCfg,
    ObsGroupCfg,
    ObsTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
    VelocityCommandCfg,
)
from legged_lab.mdp import events, rewards, terminations
from legged_lab.mdp import observations as obs
from legged_lab.robots import RobotCfg
from legged_lab.sim.scene import SceneCfg


def policy_observations(noise: bool) -> ObsGroupCfg:
    """Proprioception a real robot has, in policy.md's term names."""
    return ObsGroupCfg(noise=noise, terms={
        "base_lin_vel": ObsTermCfg(obs.base_lin_vel, scale=2.0, noise=0.1),
        "base_ang_vel": ObsTermCfg(obs.base_ang_vel, scale=0.25, noise=0.2),
        "projected_gravity": ObsTermCfg(obs.projected_gravity, noise=0.05),
        "velocity_command": ObsTermCfg(obs.velocity_command),
        "joint_pos_rel": ObsTermCfg(obs.joint_pos_rel, noise=0.01),
        "joint_vel": ObsTermCfg(obs.joint_vel, scale=0.05, noise=1.5),
        "last_action": ObsTermCfg(obs.last_action),
    })


def locomotion_terminations() -> dict[str, TerminationTermCfg]:
    """Time-out, a non-foot body on the ground, or the trunk tilted past 1 rad."""
    return {
        "time_out": TerminationTermCfg(terminations.time_out, time_out=True),
        "illegal_contact": TerminationTermCfg(terminations.illegal_contact),
        "bad_orientation": TerminationTermCfg(terminations.bad_orientation, params={"limit_angle": 1.0}),
    }


def locomotion_events() -> dict[str, EventTermCfg]:
    """Ground friction and base mass randomized at startup, random start pose and pushes."""
    return {
        "ground_friction": EventTermCfg(events.randomize_ground_friction, mode="startup",
                                        params={"friction_range": (0.5, 1.25)}),
        "base_mass": EventTermCfg(events.randomize_base_mass, mode="startup",
                                  params={"added_mass_range": (-0.5, 1.5), "com_range": 0.02}),
        "reset_base": EventTermCfg(events.reset_base, mode="reset",
                                   params={"yaw_range": 3.14159, "lin_vel_range": 0.5, "ang_vel_range": 0.5}),
        "reset_joints": EventTermCfg(events.reset_joints, mode="reset", params={"position_scale": (0.8, 1.2)}),
        "push": EventTermCfg(events.push_base, mode="interval", interval_s=(10.0, 15.0),
                             params={"velocity_range": (-0.5, 0.5)}),
    }


def velocity_env_cfg(robot: RobotCfg) -> EnvCfg:
    critic = policy_observations(noise=False)
    critic.terms["base_height"] = ObsTermCfg(obs.base_height)
    critic.terms["feet_contact"] = ObsTermCfg(obs.feet_contact)
    return EnvCfg(
        num_envs=4096,
        robot=robot,
        # 250 Hz physics, 50 Hz policy (mjlab's Go1 rates).
        scene=SceneCfg(timestep=0.004),
        decimation=5,
        episode_length_s=20.0,
        commands=VelocityCommandCfg(lin_vel_x=(-1.0, 1.0), lin_vel_y=(-0.5, 0.5), ang_vel_z=(-1.0, 1.0)),
        observations={"policy": policy_observations(noise=True), "critic": critic},
        rewards={
            "track_lin_vel_xy": RewardTermCfg(rewards.track_lin_vel_xy_exp, weight=1.5, params={"std": 0.5}),
            "track_ang_vel_z": RewardTermCfg(rewards.track_ang_vel_z_exp, weight=0.75, params={"std": 0.5}),
            "lin_vel_z": RewardTermCfg(rewards.lin_vel_z_l2, weight=-2.0),
            "ang_vel_xy": RewardTermCfg(rewards.ang_vel_xy_l2, weight=-0.05),
            "flat_orientation": RewardTermCfg(rewards.flat_orientation_l2, weight=-1.0),
            "joint_torques": RewardTermCfg(rewards.joint_torques_l2, weight=-2.0e-4),
            "joint_acc": RewardTermCfg(rewards.joint_acc_l2, weight=-2.5e-7),
            "action_rate": RewardTermCfg(rewards.action_rate_l2, weight=-0.01),
            "joint_pos_limits": RewardTermCfg(rewards.joint_pos_limits, weight=-10.0),
            "feet_air_time": RewardTermCfg(rewards.feet_air_time, weight=0.5, params={"threshold_s": 0.3}),
            "undesired_contacts": RewardTermCfg(rewards.undesired_contacts, weight=-1.0),
            "stand_still": RewardTermCfg(rewards.stand_still, weight=-0.1),
        },
        terminations=locomotion_terminations(),
        events=locomotion_events(),
    )


def velocity_agent_cfg(experiment_name: str) -> AgentCfg:
    return AgentCfg(max_iterations=1500, num_steps_per_env=24, save_interval=50, experiment_name=experiment_name)
