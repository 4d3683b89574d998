"""MIMOC: imitation of model-based (convex MPC) references, for any quadruped with a dataset.

The policy never sees the reference: it observes proprioception, the command and the gait clock.
The references only shape the reward (``sum_phi w_phi sum_i exp(-sigma_phi ||phi_ref_i - phi_i||^2)``,
sigma from the dataset) and set the start state of each episode (reference-state init). Per-robot
files in ``robots/`` give the dataset and what their robot needs.
"""

from __future__ import annotations

from legged_lab.agent import AgentCfg, PpoCfg
from legged_lab.envs.cfg import (
    EnvCfg,
    EventTermCfg,
    ObsGroupCfg,
    ObsTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from legged_lab.mdp import events, terminations
from legged_lab.mdp import observations as obs
from legged_lab.robots import RobotCfg
from legged_lab.sim.scene import SceneCfg
from tasks.mimoc import mdp
from tasks.mimoc.reference import ReferenceCommand, ReferenceCommandCfg

# Tracked quantity -> (importance per second, number of elements i in its sum). The term weight is
# importance / elements, so each quantity contributes at most its importance per second. The
# dataset widths are wide (sigma = (2 / range)^2: a 0.5 m/s velocity error still earns 76 % of the
# term), so the base velocities, what the commands ask for, get the largest importance: with them
# at 2 / 1 (and per-term widths) the policy learns to stand on the spot (96 envs on CPU: episodes 0.5 -> 2.9 s,
# velocity error flat at 0.47 m/s).
TRACKING = {
    "joint_pos": ("joint_pos", 1.0, 12),
    "joint_vel": ("joint_vel", 0.5, 12),
    "joint_torque": ("joint_torque", 0.5, 12),
    "base_pos": ("base_pos", 1.0, 1),
    "base_lin_vel": ("base_lin_vel_b", 3.0, 1),
    "base_orientation": ("base_rpy", 0.5, 1),
    "base_ang_vel": ("base_ang_vel_b", 1.5, 1),
    "foot_pos": ("foot_pos", 1.0, 4),
    "foot_vel": ("foot_vel", 0.5, 4),
}


def policy_observations(noise: bool, gait_period_s: float) -> ObsGroupCfg:
    """What MIMOC observes, nothing more: joint positions and velocities, base height, base linear
    velocity (base frame), angular velocity, the command, and cos/sin of the gait phase."""
    return ObsGroupCfg(noise=noise, terms={
        "joint_pos_rel": ObsTermCfg(obs.joint_pos_rel, noise=0.01),
        "joint_vel": ObsTermCfg(obs.joint_vel, scale=0.05, noise=1.5),
        "base_height": ObsTermCfg(obs.base_height, noise=0.02),
        "base_lin_vel": ObsTermCfg(obs.base_lin_vel, scale=2.0, noise=0.1),
        "base_ang_vel": ObsTermCfg(obs.base_ang_vel, scale=0.25, noise=0.2),
        "velocity_command": ObsTermCfg(obs.velocity_command),
        "gait_clock": ObsTermCfg(mdp.gait_clock, params={"period_s": gait_period_s}),
    })


def mimoc_env_cfg(robot: RobotCfg, datasets: list[str], gait_period_s: float, added_mass_kg: tuple[float, float],
                  torque_term: bool = True, width: str = "element") -> EnvCfg:
    """``gait_period_s`` is the reference gait's period (written into the policy metadata so that a
    deployment advances the clock); ``added_mass_kg`` the base-mass randomization range; ``width``
    how the reward widths come from the dataset: "element" (default), the formula over each element's
    own reference values (a sigma per joint and per foot), or "term", one sigma over all elements of
    a quantity (all 12 joints share one: the joints' ranges differ, so that width is 3-50x wider
    than each joint's own, and joint imitation earns nearly nothing; trained that way the policy stands still)."""
    critic = policy_observations(noise=False, gait_period_s=gait_period_s)
    # Privileged robot state for the value function (still no reference).
    critic.terms["projected_gravity"] = ObsTermCfg(obs.projected_gravity)
    critic.terms["feet_contact"] = ObsTermCfg(obs.feet_contact)
    rewards = {}
    for name, (quantity, importance, elements) in TRACKING.items():
        func = mdp.joint_torque_exp if quantity == "joint_torque" else mdp.tracking_exp
        params = {} if quantity == "joint_torque" else {"quantity": quantity}
        weight = importance / elements if (torque_term or quantity != "joint_torque") else 0.0
        rewards[name] = RewardTermCfg(func, weight=weight, params=params)
    return EnvCfg(
        num_envs=4096,
        robot=robot,
        # 500 Hz physics, 100 Hz policy: the reference's rates.
        scene=SceneCfg(timestep=0.002),
        decimation=5,
        episode_length_s=5.0,
        commands=ReferenceCommandCfg(datasets=list(datasets), episode_length_s=(1.0, 5.0), width=width),
        command_class=ReferenceCommand,
        observations={"policy": policy_observations(noise=True, gait_period_s=gait_period_s), "critic": critic},
        rewards=rewards,
        terminations={
            "time_out": TerminationTermCfg(mdp.episode_time_out, time_out=True),
            # The end of the reference is not a failure either: the value bootstraps through it.
            "reference_end": TerminationTermCfg(mdp.reference_end, time_out=True),
            "illegal_contact": TerminationTermCfg(terminations.illegal_contact),
        },
        events={
            "ground_friction": EventTermCfg(events.randomize_ground_friction, mode="startup",
                                            params={"friction_range": (0.5, 1.25)}),
            "base_mass": EventTermCfg(events.randomize_base_mass, mode="startup",
                                      params={"added_mass_range": added_mass_kg, "com_range": 0.02}),
            "reset_to_reference": EventTermCfg(mdp.reset_to_reference, mode="reset"),
            # Planar base-velocity kicks (m/s) every 2-4 s: within the 1-5 s episodes most see one.
            "push": EventTermCfg(events.push_base, mode="interval", interval_s=(2.0, 4.0),
                                 params={"velocity_range": (-0.4, 0.4)}),
        },
    )


def mimoc_agent_cfg(experiment_name: str) -> AgentCfg:
    return AgentCfg(
        max_iterations=500, num_steps_per_env=24, save_interval=50, experiment_name=experiment_name,
        actor_hidden_dims=[256, 256, 256], critic_hidden_dims=[256, 256, 256], activation="elu",
        # Residuals of 0.5 x action_scale rad at the start: wider noise throws the robot off the
        # reference within a few steps and the 1-5 s episodes then teach little.
        init_noise_std=0.5,
        algorithm=PpoCfg(entropy_coef=0.005),
    )
