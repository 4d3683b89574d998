"""Jumping: RL that imitates optimized, simulation-verified jumps (MIMOC style), for any quadruped
with a jump library.

* Reference: a library of jumps (``tools.warmstart.export``): each the kino-dynamic plan of
  ``tools.trajopt`` for a sampled 5-parameter command, as the MuJoCo tracking rollout that verified
  it executed it (states and torques at the policy rate).
* Episode: starts at take-off preparation (frame 0, standing before the push) of a random jump of
  the library, with that jump's obstacle box in the world, and ends at the jump's last frame (the
  plan plus a hold), at an unsafe event, or once the base is ``MAX_BASE_POS_ERROR`` from the plan.
* Policy: proprioception, the 5-parameter command and the jump clock (progress and the plan's
  contact flags); it never sees the reference states.
* Rewards: squared exponentials of the tracking errors of the reference's joint positions,
  velocities and torques, base position, orientation and velocities, and foot positions.
* Success: the episode reaches its last frame safely and the robot stands in the landing zone
  (``mdp.jump_end``); ``env.command`` counts it.
"""

from __future__ import annotations

import dataclasses

import mujoco

from legged_lab.agent import AgentCfg, PpoCfg
from legged_lab.envs.cfg import (
    ActionCfg,
    EnvCfg,
    EventTermCfg,
    ObsGroupCfg,
    ObsTermCfg,
    RewardTermCfg,
    TerminationTermCfg,
)
from legged_lab.mdp import events, rewards
from legged_lab.mdp import observations as obs
from legged_lab.robots import RobotCfg
from legged_lab.sim.scene import SceneCfg
from tasks.jumping import mdp
from tasks.jumping.reference import (
    OBSTACLE_DEPTH,
    OBSTACLE_GEOM,
    OBSTACLE_HALF_HEIGHT,
    OBSTACLE_HALF_WIDTH,
    PARKED_Z,
    JumpCommandCfg,
    JumpReference,
)

# Tracked quantity -> (importance per second, std in SI units). Stds are about the errors a good
# imitation keeps over a jump (joints 0.3 rad, base 0.1 m, ...), so each term is ~0.4 or more when
# the motion is roughly right and falls off quickly when it is not.
TRACKING = {
    "joint_pos": (1.0, 0.3),  # rad
    "joint_vel": (0.3, 4.0),  # rad/s
    "joint_torque": (0.3, 6.0),  # N·m
    "base_pos": (2.0, 0.1),  # m
    "base_lin_vel": (1.0, 0.6),  # m/s
    "base_ang_vel": (0.3, 2.0),  # rad/s
    "feet_pos": (1.0, 0.08),  # m
}
ORIENTATION = (1.0, 0.3)  # importance per second, std rad
# m: an episode ends once the base is this far from the plan's base (mdp.off_reference). Several
# times the base_pos std and twice the landing tolerance, so imperfect tracking goes on; short of
# the 0.3 m of the shortest jump, so standing still through any jump ends the episode.
MAX_BASE_POS_ERROR = 0.25


def with_obstacle(robot: RobotCfg) -> RobotCfg:
    """The robot config whose scene also holds the obstacle box (a mocap body that each world moves at reset)."""
    inner = robot.spec_edit

    def edit(spec: mujoco.MjSpec) -> None:
        if inner is not None:
            inner(spec)
        # a mocap body: each world moves its box through data.mocap_pos (per world in MuJoCo Warp)
        body = spec.worldbody.add_body(name=OBSTACLE_GEOM, mocap=True, pos=[0.0, 0.0, PARKED_Z])
        body.add_geom(name=OBSTACLE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[OBSTACLE_DEPTH / 2, OBSTACLE_HALF_WIDTH, OBSTACLE_HALF_HEIGHT], rgba=[0.8, 0.3, 0.2, 1.0])
        spec.add_exclude(bodyname1="world", bodyname2=OBSTACLE_GEOM)  # the box stands in the ground

    return dataclasses.replace(robot, spec_edit=edit)


def policy_observations(noise: bool) -> ObsGroupCfg:
    return ObsGroupCfg(noise=noise, terms={
        "base_lin_vel": ObsTermCfg(obs.base_lin_vel, scale=2.0, noise=0.1),
        "base_ang_vel": ObsTermCfg(obs.base_ang_vel, scale=0.25, noise=0.2),
        "projected_gravity": ObsTermCfg(obs.projected_gravity, noise=0.05),
        "jump_command": ObsTermCfg(mdp.jump_command),
        "jump_clock": ObsTermCfg(mdp.jump_clock),
        "joint_pos_rel": ObsTermCfg(obs.joint_pos_rel, noise=0.01),
        "joint_vel": ObsTermCfg(obs.joint_vel, scale=0.05, noise=1.5),
        "last_action": ObsTermCfg(obs.last_action),
    })


def jump_env_cfg(robot: RobotCfg, library: str, added_mass_kg: tuple[float, float], episode_s: float = 2.5) -> EnvCfg:
    """``library`` is the jump library path; ``episode_s`` an upper bound of the jumps' length, s
    (the jump's own last frame ends each episode)."""
    critic = policy_observations(noise=False)
    critic.terms["base_height"] = ObsTermCfg(obs.base_height)
    critic.terms["feet_contact"] = ObsTermCfg(obs.feet_contact)
    reward_terms = {name: RewardTermCfg(mdp.tracking_exp, weight=w, params={"quantity": name, "std": std})
                    for name, (w, std) in TRACKING.items()}
    reward_terms["base_orientation"] = RewardTermCfg(mdp.orientation_exp, weight=ORIENTATION[0],
                                                     params={"std": ORIENTATION[1]})
    reward_terms["action_rate"] = RewardTermCfg(rewards.action_rate_l2, weight=-0.005)
    return EnvCfg(
        num_envs=4096,
        robot=with_obstacle(robot),
        # 500 Hz physics (the verifying rollout's), 100 Hz policy (the library's frame rate).
        scene=SceneCfg(timestep=0.002),
        decimation=5,
        episode_length_s=episode_s,
        # a jump's joints travel ~1 rad from the default pose
        actions=ActionCfg(scale=0.5),
        commands=JumpCommandCfg(library=library),
        command_class=JumpReference,
        observations={"policy": policy_observations(noise=True), "critic": critic},
        rewards=reward_terms,
        terminations={
            "jump_end": TerminationTermCfg(mdp.jump_end, time_out=True,
                                           params={"max_base_pos_error": MAX_BASE_POS_ERROR}),
            "unsafe": TerminationTermCfg(mdp.unsafe_end),
            "off_reference": TerminationTermCfg(mdp.off_reference,
                                                params={"max_base_pos_error": MAX_BASE_POS_ERROR}),
        },
        events={
            "ground_friction": EventTermCfg(events.randomize_ground_friction, mode="startup",
                                            params={"friction_range": (0.7, 1.25)}),
            "base_mass": EventTermCfg(events.randomize_base_mass, mode="startup",
                                      params={"added_mass_range": added_mass_kg, "com_range": 0.01}),
            "reset_to_jump_start": EventTermCfg(mdp.reset_to_jump_start, mode="reset"),
        },
    )


def jump_agent_cfg(experiment_name: str) -> AgentCfg:
    return AgentCfg(max_iterations=1000, num_steps_per_env=24, save_interval=100, experiment_name=experiment_name,
                    actor_hidden_dims=[512, 256, 128], critic_hidden_dims=[512, 256, 128], init_noise_std=0.5,
                    algorithm=PpoCfg())
