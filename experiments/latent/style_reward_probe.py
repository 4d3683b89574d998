"""What candidate style rewards pay real gaits, wrong gaits, and motion that is no gait at all.

    python experiments/latent/style_reward_probe.py [--out experiments/latent/style_reward_probe.json]

The task's style reward (``tasks.latent_style.mdp.style_agreement``) is the encoder's probability of
the commanded code on the policy's own last T steps. An encoder trained only on data can give any
code to motion unlike the data, so a policy may earn style reward without the gait. This script
scores three candidates on the same windows, each against every gait's code library of
``style_go1.pt``:

- ``held_code``: the task's reward with a library code held (what training does; the code's phase
  is not the motion's);
- ``held_code_gated``: the held code's agreement times the share of feet that lift and land in the
  window (``style_agreement(stepping_gate=True)``, the task's reward since 2026-12-17);
- ``best_code``: the same agreement with the library code that fits the window best (the commanded
  gait with its phase tracked);
- ``cluster_code`` / ``cluster_code_gated``: the task's reward since session 33
  (``style_cluster_agreement``, without / with the stepping gate): the best-fitting library code
  again, but its agreement is the geometric mean over slots, so every slot has to agree;
- ``motion_distance``: the mean squared distance, each feature group weighted equally, from the
  window to the nearest decoded library window of the gait (normalized units; lower is closer;
  ``StyleModel.library_motion_distance``);
- ``cluster_code_gated_motion``: the task's reward since session 35: ``cluster_code_gated`` times
  ``exp(-motion_distance / motion_scale)``, the scale the task uses (``--motion-scale``).

``contact_swap`` asks whether the model reads the feet: the reward (``cluster_code``) of held-out
windows of gait g whose foot contacts are replaced by those of gait h's windows (``g_joints+h_contacts``).

Windows: the held-out test data of each gait (every 4th start), the env standing still under zero
actions, and the session-7 CPU policy (``cpu_results/latent_style_go1_cpu.pt``, which learned to
shuffle its feet) with codes forced per world (``forced_style=split``), 24 worlds, seed 3. With
``--gpu-policy CKPT`` also that policy's windows, one set per commanded gait
(``gpu_policy_cmd_<gait>``; session 35's checkpoint is not in git, its scores are in the json).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent


def data_windows(m, path, stride: int = 4) -> torch.Tensor:
    from tools.latent.data import load_episodes

    eps = load_episodes(str(path), ",".join(m.feature_names), None, None)
    return torch.stack([torch.as_tensor(f[s : s + m.T]) for f in eps.feats
                        for s in range(0, len(f) - m.T + 1, stride)]).float()


@torch.no_grad()
def env_windows(checkpoint: str | None, steps: int = 200, settle: int = 60, num_envs: int = 24) -> torch.Tensor:
    """(N, T, D) windows of latent-style-go1 on CPU: a policy's, or zero actions (standing) if None.
    Row i comes from world i mod num_envs, which holds gait (i mod num_envs) mod n_gaits."""
    from legged_lab.runner import load_policy, load_run_cfg, make_env
    from tasks.latent_style.mdp import scored_window

    cfg = load_run_cfg(["task=latent-style-go1", f"env.num_envs={num_envs}", "device=cpu", "seed=3",
                        "env.commands.forced_style=split"])
    env = make_env(cfg)
    if checkpoint is None:
        policy = lambda obs: torch.zeros(env.num_envs, env.num_actions)  # noqa: E731
        torch.manual_seed(cfg.seed)  # as load_policy does, so both rollouts draw the same stream
    else:
        policy = load_policy(env, cfg, checkpoint)
    out = []
    with torch.inference_mode():
        obs = env.reset()
        for t in range(steps):
            obs, *_ = env.step(policy(obs))
            if t >= settle and t % 4 == 0:
                out.append(scored_window(env, after_step=True)[0].clone())
    return torch.cat(out)


@torch.no_grad()
def score(m, windows: torch.Tensor, motion_scale: float) -> dict:
    from tasks.latent_style.mdp import best_code_agreement, stepping_share
    from tools.latent.models.cvae import one_hot

    log_probs = torch.log_softmax(m.encode_logits(windows), -1)  # (N, n_codes, n_classes)
    probs = log_probs.exp()
    table = m.library_motion_distance(windows)  # (N, G, M)
    stepping = stepping_share(windows, m.feature_slice("foot_contact"))  # (N,)
    out = {}
    for g, name in enumerate(m.gait_names):
        keep = m.library_weights[g] > 0
        codes = one_hot(m.library[g][keep], m.n_classes).float()  # (M, n_codes, n_classes)
        w = m.library_weights[g][keep]
        agree = torch.einsum("nck,mck->nm", probs, codes) / m.n_codes  # (N, M)
        dist = table[:, g][:, keep].min(1).values  # (N,)
        held = (agree * w).sum(1)
        cluster = best_code_agreement(log_probs, m.library[g][keep].expand(len(windows), -1, -1),
                                      torch.ones(len(windows), int(keep.sum()), dtype=torch.bool))
        out[name] = {"held_code": float(held.mean()), "held_code_gated": float((held * stepping).mean()),
                     "best_code": float(agree.max(1).values.mean()),
                     "cluster_code": float(cluster.mean()), "cluster_code_gated": float((cluster * stepping).mean()),
                     "motion_distance": float(dist.mean()),
                     "cluster_code_gated_motion": float((cluster * stepping * torch.exp(-dist / motion_scale)).mean())}
    return out


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--out", default=str(HERE / "style_reward_probe.json"))
    a.add_argument("--style", default=str(HERE / "style_go1.pt"))
    a.add_argument("--policy", default=str(HERE / "cpu_results" / "latent_style_go1_cpu.pt"))
    a.add_argument("--gpu-policy", default=None, help="a trained checkpoint to score per commanded gait")
    a.add_argument("--motion-scale", type=float, default=None,
                   help="the style reward's motion_scale (default: the task's, from its reward config)")
    args = a.parse_args(argv)
    sys.path.insert(0, str(HERE.parents[1]))
    from legged_lab.runner import load_run_cfg
    from tools.latent.style import StyleModel

    scale = args.motion_scale or load_run_cfg(["task=latent-style-go1"]).env.rewards["style"].params["motion_scale"]
    torch.manual_seed(0)
    m = StyleModel.load(args.style)
    sets = {f"data_{g}": data_windows(m, HERE / "data" / "test" / f"go1_{g}.npz") for g in m.gait_names}
    sets["env_standing"] = env_windows(None, steps=120)
    sets["cpu_policy_shuffle"] = env_windows(args.policy)
    if args.gpu_policy:
        n = 24
        w = env_windows(args.gpu_policy, steps=260, settle=80, num_envs=n)
        gait = (torch.arange(len(w)) % n) % len(m.gait_names)
        for i, g in enumerate(m.gait_names):
            sets[f"gpu_policy_cmd_{g}"] = w[gait == i]
    contact = m.feature_slice("foot_contact")
    swapped = {}
    for g in m.gait_names:
        for h in m.gait_names:
            if g != h:
                a, b = sets[f"data_{g}"], sets[f"data_{h}"]
                k = min(len(a), len(b))
                x = a[:k].clone()
                x[:, :, contact] = b[:k, :, contact]
                swapped[f"{g}_joints+{h}_contacts"] = {lib: v["cluster_code"] for lib, v in score(m, x, scale).items()}
    result = {"style_file": Path(args.style).name, "motion_scale": scale,
              "gpu_policy": Path(args.gpu_policy).name if args.gpu_policy else None,
              "windows": {k: len(v) for k, v in sets.items()},
              "scores": {k: score(m, v, scale) for k, v in sets.items()}, "contact_swap": swapped}
    Path(args.out).write_text(json.dumps(result, indent=1))
    for k, per_gait in result["scores"].items():
        print(f"{k:20s} " + "  ".join(f"{g}: " + " ".join(f"{v:.2f}" for v in s.values()) for g, s in per_gait.items()))
    for k, per_gait in swapped.items():
        print(f"{k:26s} " + "  ".join(f"{g}: {v:.2f}" for g, v in per_gait.items()))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
