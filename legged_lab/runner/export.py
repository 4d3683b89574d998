"""What an exported policy carries beside its network (the metadata of ``docs/formats/policy.md``)."""

from __future__ import annotations

from typing import Any

from legged_lab.envs.env import LeggedEnv
from legged_lab.io.policy_export import actuator_metadata


def policy_metadata(env: LeggedEnv, task: str) -> dict[str, Any]:
    """The metadata policy.md requires in every exported ONNX policy, and the actuator law training applied."""
    return {
        "robot": env.robot.name,
        "task": task,
        "joint_names": env.joint_names,
        "default_joint_pos": env.default_joint_pos.tolist(),
        "kp": env.kp.tolist(),
        "kd": env.kd.tolist(),
        "torque_limit": env.torque_limit.tolist(),
        "action_scale": env.action_scale,
        "action": {"type": "joint_pos_residual"},
        "control_dt": repr(env.dt),
        "physics_dt": repr(env.physics_dt),
        "observation": env.observation_layout("policy"),
        "commands": [env.command.ranges()],
        **actuator_metadata(env.actuator.params, env.cfg.actuator.type),
    }
