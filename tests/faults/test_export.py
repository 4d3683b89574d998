"""ONNX export: the metadata must state the torque limit that training applied."""

from __future__ import annotations

import numpy as np
import torch

from legged_lab.io import policy_export
from legged_lab.runner import load_run_cfg, make_env, policy_metadata


def _limit_from_metadata(md: dict, qd: np.ndarray) -> np.ndarray:
    """The torque limit a reader of the file applies at joint speeds qd (J,) rad/s, N·m, as
    policy.md states it: the constant ``torque_limit``, or the ``actuator`` entry's law."""
    entry = md.get("actuator")
    if entry is None:
        return np.asarray(md["torque_limit"], dtype=float)
    no_load = np.array([np.inf if v is None else v for v in entry["no_load_speed_rad_per_s"]])
    line = np.maximum(np.asarray(entry["stall_torque_Nm"]) * (1.0 - np.abs(qd) / no_load), 0.0)
    return np.minimum(np.asarray(entry["torque_limit_Nm"]), line)


def test_exported_metadata_reproduces_the_dc_motor_limit(fault, tmp_path):
    env = make_env(load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=1"]))
    assert env.cfg.actuator.type == "dc_motor"
    metadata = policy_metadata(env, "velocity-go1")
    if hasattr(policy_export, "actuator_metadata"):
        metadata.update(policy_export.actuator_metadata(env.actuator.params, env.cfg.actuator.type))
    obs_dim = sum(t["dim"] for t in metadata["observation"])
    path = tmp_path / "policy.onnx"
    policy_export.export_policy_onnx(torch.nn.Linear(obs_dim, env.num_actions), obs_dim, path, metadata)
    md = policy_export.read_policy_metadata(path)

    # Training's limit at a few speeds: a PD error far beyond the limit, so the torque is clipped.
    act = env.actuator
    act.params["motor_strength"].fill_(1.0)
    act.set_command(torch.full((1, env.num_joints), 50.0))
    vmax = env.velocity_limit
    problems = []
    for fraction in (0.0, 0.5, 1.0, 1.4):
        qd = (fraction * vmax).reshape(1, -1)
        tau = act.compute(torch.zeros(1, env.num_joints), qd)[0].numpy()
        declared = _limit_from_metadata(md, qd[0].numpy())
        if not np.allclose(np.abs(tau), declared, rtol=1e-5, atol=1e-4):
            problems.append(f"at {fraction} x velocity limit: training {np.abs(tau)[:3].round(3).tolist()} N·m, "
                            f"file says {declared[:3].round(3).tolist()}")
    fault.check(not problems, "silent_wrong", "; ".join(problems) or "limit reproduced at 4 speeds")
