"""What bc_probe.py and dagger_probe.py share: torques as the task's PD actions, and a supervised fit
of a checkpoint's actor that keeps its outputs where it is not being taught."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import torch

SUMMARY = ("gait_recognition_rate", "vel_error_mps", "fall_rate", "style_reward", "stepping_share",
           "duty_factor/pace", "confusion/pace")
"""Keys of an ``eval_policy.py`` result a probe reports (the file keeps all)."""


def pd_action(q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor, kp: torch.Tensor, kd: torch.Tensor,
              default: torch.Tensor, scale: float) -> torch.Tensor:
    """(..., J) the action whose PD law ``tau = kp (default + scale * a - q) - kd qd`` gives ``tau``
    (N·m) at joint state ``q`` (rad), ``qd`` (rad/s)."""
    return (q + (tau + kd * qd) / kp - default) / scale


def act(model, obs: torch.Tensor) -> torch.Tensor:
    """(B, J) the deterministic action of an rsl-rl actor on the policy group ``obs`` (B, obs_dim)."""
    from tensordict import TensorDict

    return model(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))


def fit_actor(actor, obs: torch.Tensor, target: torch.Tensor, anchor_obs: torch.Tensor | None,
              anchor_weight: float, epochs: int, lr: float, batch: int = 512, reference=None) -> dict:
    """Regress ``actor``'s MLP (its observation normalizer and std stay as trained) on ``target`` (N, J)
    at ``obs`` (N, obs_dim), plus ``anchor_weight`` times the squared change of its outputs at
    ``anchor_obs`` against ``reference`` (default: the actor as it was before the fit). In place."""
    reference = reference if reference is not None else copy.deepcopy(actor).eval()
    with torch.no_grad():
        anchor_target = act(reference, anchor_obs) if anchor_obs is not None else None
        before = float((act(actor, obs) - target).pow(2).mean())
    actor.train()
    params = [p for name, p in actor.named_parameters() if name.startswith("mlp.")]
    opt = torch.optim.Adam(params, lr=lr)
    loss_fit = loss_anchor = torch.zeros(())
    for _ in range(epochs):
        perm = torch.randperm(len(obs))
        for i in range(0, len(perm), batch):
            idx = perm[i : i + batch]
            loss_fit = (act(actor, obs[idx]) - target[idx]).pow(2).mean()
            loss = loss_fit
            if anchor_obs is not None:
                j = torch.randint(len(anchor_obs), (len(idx),))
                loss_anchor = (act(actor, anchor_obs[j]) - anchor_target[j]).pow(2).mean()
                loss = loss + anchor_weight * loss_anchor
            opt.zero_grad()
            loss.backward()
            opt.step()
    actor.eval()
    with torch.no_grad():
        after = float((act(actor, obs) - target).pow(2).mean())
        drift = float((act(actor, anchor_obs) - anchor_target).pow(2).mean()) if anchor_obs is not None else 0.0
    return {"samples": len(obs), "fit_mse_before": before, "fit_mse_after": after, "anchor_mse_after": drift,
            "last_batch_fit_mse": float(loss_fit.detach()), "last_batch_anchor_mse": float(loss_anchor.detach())}


def evaluate(checkpoint: Path, out: Path, num_envs: int, steps: int) -> dict:
    """``eval_policy.py`` on the CPU (the task's own scoring: split styles, default-pose starts): its
    ``SUMMARY`` keys and the file it wrote."""
    script = Path(__file__).resolve().parent / "eval_policy.py"
    subprocess.run([sys.executable, str(script), "--checkpoint", str(checkpoint), "--num-envs", str(num_envs),
                    "--steps", str(steps), "--device", "cpu", "--out", str(out)], check=True, stdout=subprocess.DEVNULL)
    result = json.loads(Path(out).read_text())
    return {**{k: v for k, v in result.items() if k.startswith(SUMMARY)}, "file": str(out)}


def add_fit_arguments(parser, epochs: int, lr: float) -> None:
    """The options both probes share: the fit, its anchor, the final evaluation and the seed."""
    parser.add_argument("--epochs", type=int, default=epochs, help="passes over the labelled data (per fit)")
    parser.add_argument("--lr", type=float, default=lr, help="Adam learning rate of the actor's MLP")
    parser.add_argument("--anchor-steps", type=int, default=200, help="policy steps of own rollouts for the anchor")
    parser.add_argument("--anchor-weight", type=float, default=1.0)
    parser.add_argument("--eval-envs", type=int, default=48, help="worlds of the final eval_policy.py run")
    parser.add_argument("--eval-steps", type=int, default=500, help="policy steps of the final eval_policy.py run")
    parser.add_argument("--seed", type=int, default=0)


def pd_constants(env) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, float]:
    """The env's PD law on the CPU: kp (J,) N·m/rad, kd (J,) N·m·s/rad, default joint positions (J,)
    rad (the same for every world), and the action scale, rad per unit action."""
    kp, kd = env.actuator.kp_default[0].cpu(), env.actuator.kd_default[0].cpu()
    default = env.default_joint_pos.reshape(-1, env.num_actions)[0].cpu()
    return kp, kd, default, float(env.action_scale)


def load_actor(env, cfg, checkpoint: str):
    """(runner, actor, a frozen copy of the actor as loaded) for ``checkpoint`` of ``cfg``'s task."""
    from legged_lab.runner import Runner, load_checkpoint

    runner = Runner(env, cfg.agent, None, "cpu", cfg.task)
    load_checkpoint(runner, checkpoint, "cpu", "checkpoint", actor_only=True)
    actor = runner.alg.actor
    return runner, actor, copy.deepcopy(actor).eval()


def own_rollouts(env, policy, steps: int, worlds: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``policy``'s observations (N, obs_dim) over ``steps`` policy steps from a reset, in the worlds of
    ``worlds`` (num_envs,) bool (the anchor's states), and (num_envs,) bool: the world fell."""
    obs_kept = []
    fell = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    with torch.inference_mode():
        obs = env.reset()
        for _ in range(steps):
            obs_kept.append(obs["policy"][worlds].clone())
            obs, _, done, _ = env.step(policy(obs))
            fell |= done & env.terminations.terminated
    return torch.cat(obs_kept), fell


def save_with_actor(checkpoint: dict, actor, path: Path) -> None:
    """``checkpoint`` (a loaded rsl-rl checkpoint) with ``actor``'s weights, written to ``path``; the
    critic and optimizer stay the checkpoint's, so PPO can resume from it."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save({**checkpoint, "actor_state_dict": actor.state_dict()}, path)


def log_rows_per_step(env, raw: dict) -> int:
    """How many rows of a reference log (its ``time`` column, s) one policy step of ``env`` spans."""
    log_dt = float(raw["time"][1] - raw["time"][0])
    rows = round(env.dt / log_dt)
    if rows < 1 or abs(rows * log_dt - env.dt) > 1e-9:
        raise SystemExit(f"reference log at {1 / log_dt:g} Hz: the env's policy step of {env.dt} s is not a whole "
                         "number of its rows")
    return rows
