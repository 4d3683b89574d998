"""Event terms: ``func(env, mask, **params)`` with ``mask`` (num_envs,) bool of the worlds it applies to.

Events write masked values (``torch.where``), never index with host-side world ids.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from legged_lab.utils.math import quat_from_yaw

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


def _uniform(env: LeggedEnv, shape, lo: float, hi: float) -> torch.Tensor:
    return lo + (hi - lo) * torch.rand(shape, device=env.device)


def reset_base(env: LeggedEnv, mask: torch.Tensor, xy_range: float = 0.0, yaw_range: float = 3.14159,
               lin_vel_range: float = 0.5, ang_vel_range: float = 0.5) -> None:
    """Base start state: position offset (m), heading (rad) and velocities (m/s, rad/s) drawn uniformly."""
    n, b, v = env.num_envs, env.base_qpos_adr, env.base_qvel_adr
    q = env.reset_qpos
    q[:, b : b + 2] += _uniform(env, (n, 2), -xy_range, xy_range)
    q[:, b + 3 : b + 7] = quat_from_yaw(_uniform(env, (n,), -yaw_range, yaw_range))
    env.reset_qvel[:, v : v + 3] = _uniform(env, (n, 3), -lin_vel_range, lin_vel_range)
    env.reset_qvel[:, v + 3 : v + 6] = _uniform(env, (n, 3), -ang_vel_range, ang_vel_range)


def reset_joints(env: LeggedEnv, mask: torch.Tensor, position_scale: tuple[float, float] = (0.5, 1.5),
                 velocity_range: float = 0.0) -> None:
    """Joint start positions: the default pose scaled by a uniform factor, clipped to the range."""
    n, j = env.num_envs, env.num_joints
    scale = _uniform(env, (n, j), *position_scale)
    q = (env.default_joint_pos * scale).clamp(env.joint_pos_limits[:, 0], env.joint_pos_limits[:, 1])
    env.reset_qpos[:, env.joint_qpos_idx] = q
    env.reset_qvel[:, env.joint_qvel_idx] = _uniform(env, (n, j), -velocity_range, velocity_range)


def push_base(env: LeggedEnv, mask: torch.Tensor, velocity_range: tuple[float, float] = (-0.5, 0.5)) -> None:
    """Add a random planar base velocity (m/s) to the worlds in ``mask``, as a push would."""
    v = env.base_qvel_adr
    kick = _uniform(env, (env.num_envs, 2), *velocity_range) * mask.unsqueeze(-1)
    env.sim.qvel[:, v : v + 2] += kick


def randomize_ground_friction(env: LeggedEnv, mask: torch.Tensor, friction_range: tuple[float, float] = (0.4, 1.2)) -> None:
    """Sliding friction of the ground and the feet, per world (MuJoCo takes the max of a pair)."""
    field = env.sim.field("geom_friction")
    value = _uniform(env, (env.num_envs, 1), *friction_range)
    field[:, :, 0] = torch.where(mask.unsqueeze(-1), value.expand(-1, field.shape[1]), field[:, :, 0])


def randomize_base_mass(env: LeggedEnv, mask: torch.Tensor, added_mass_range: tuple[float, float] = (-1.0, 2.0),
                        com_range: float = 0.0) -> None:
    """Add mass (kg) to the base and shift its COM by up to ``com_range`` m per axis."""
    b = env.base_body_id
    mass = env.sim.field("body_mass")
    nominal = float(env.mj_model.body_mass[b])
    added = _uniform(env, (env.num_envs,), *added_mass_range)
    mass[:, b] = torch.where(mask, nominal + added, mass[:, b])
    if com_range > 0 and "body_ipos" in env.sim.model_fields:
        ipos = env.sim.field("body_ipos")
        nominal_ipos = torch.as_tensor(env.mj_model.body_ipos[b], dtype=torch.float32, device=env.device)
        shift = _uniform(env, (env.num_envs, 3), -com_range, com_range)
        ipos[:, b] = torch.where(mask.unsqueeze(-1), nominal_ipos + shift, ipos[:, b])


def randomize_actuator(env: LeggedEnv, mask: torch.Tensor, motor_strength: tuple[float, float] = (0.9, 1.1),
                       delay_steps: tuple[int, int] = (0, 0)) -> None:
    """Per-world motor strength (ratio) and command delay (physics steps)."""
    p = env.actuator.params
    strength = _uniform(env, (env.num_envs, env.num_joints), *motor_strength)
    p["motor_strength"].copy_(torch.where(mask.unsqueeze(-1), strength, p["motor_strength"]))
    lo, hi = delay_steps
    delay = torch.randint(lo, hi + 1, (env.num_envs,), device=env.device)
    env.actuator.delay.delay.copy_(torch.where(mask, delay, env.actuator.delay.delay))
