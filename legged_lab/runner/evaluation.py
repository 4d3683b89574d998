"""The deterministic velocity-tracking evaluation that ``legged_lab.train`` runs after training."""

from __future__ import annotations

import torch

from legged_lab.envs.env import LeggedEnv

# Per-policy-step command change (m/s, rad/s) above which evaluate_tracking counts a new command.
_COMMAND_JUMP = 0.05
# Seconds after a command change before evaluate_tracking counts a step's error.
EVAL_SETTLE_S = 1.0


@torch.inference_mode()
def evaluate_tracking(env: LeggedEnv, policy, steps: int, settle_s: float = EVAL_SETTLE_S) -> dict[str, float | None]:
    """Deterministic rollout over resampled commands; tracking errors after each command settles.

    Observation noise, pushes and randomized resets stay as configured; the error counts only
    steps at least ``settle_s`` after a command jump (a change of more than 0.05 m/s or rad/s
    in one policy step) and excludes worlds that fell. When no step could be counted (every world
    fell or reset within ``settle_s``), the errors are None rather than 0, and ``counted_samples``
    (0) and ``falls_per_env_minute`` say why.
    """
    obs = env.reset()
    lin_sum = torch.zeros((), device=env.device)
    ang_sum = torch.zeros((), device=env.device)
    count = torch.zeros((), device=env.device)
    falls = torch.zeros((), device=env.device)
    since_resample = torch.zeros(env.num_envs, device=env.device)
    for _ in range(steps):
        previous = env.command.command.clone()
        obs, _, done, _ = env.step(policy(obs))
        # A jump of the command restarts the settling time; a ramp (a reference's command moving
        # a little each step) does not, or a smoothly varying command would never count.
        changed = ((env.command.command - previous).abs() > _COMMAND_JUMP).any(-1) | done
        since_resample = torch.where(changed, torch.zeros_like(since_resample), since_resample + env.dt)
        valid = (since_resample >= settle_s) & ~done
        lin = (env.command.command[:, :2] - env.base_lin_vel_b[:, :2]).norm(dim=-1)
        ang = (env.command.command[:, 2] - env.base_ang_vel_b[:, 2]).abs()
        lin_sum += (lin * valid).sum()
        ang_sum += (ang * valid).sum()
        count += valid.sum()
        falls += (done & env.terminations.terminated).sum()
    n = float(count.item())
    return {"lin_vel_error_mps": float(lin_sum.item()) / n if n else None,
            "ang_vel_error_radps": float(ang_sum.item()) / n if n else None,
            "counted_samples": int(n),
            "falls_per_env_minute": float(falls.item()) / env.num_envs / (steps * env.dt / 60.0),
            "eval_steps": steps, "eval_envs": env.num_envs}
