"""What the style reward pays a policy in its first steps from a gait's data, with and without the history.

    python experiments/latent/history_start_probe.py --checkpoint CKPT [--gaits bound,pace,trot] [--out history_start_probe.json]

For each gait, every episode starts in a frame of the gait's data (``env.commands.start_from_data=1.0``), the code is
the gait's (``forced_style=GAIT``), and the policy acts deterministically. Per step the task's style
reward term (``mdp.style_cluster_agreement`` with the task's parameters) is averaged over the worlds,
once with ``env.commands.start_with_history=true`` (the window holds the frame's past) and once
without (the window fills from the start, so the reward is zero for T-1 steps). With the history,
the curve shows what leaving the gait costs from the first step on: the signal PPO gets for it.
24 worlds on the CPU, seed 3.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent


@torch.no_grad()
def reward_curve(checkpoint: str, gait: str, history: bool, steps: int, num_envs: int) -> list[float]:
    from legged_lab.runner import load_policy, load_run_cfg, make_env
    from tasks.latent_style import mdp

    cfg = load_run_cfg(["task=latent-style-go1", f"env.num_envs={num_envs}", "device=cpu", "seed=3",
                        "env.commands.start_from_data=1.0", f"env.commands.forced_style={gait}",
                        f"env.commands.start_with_history={str(history).lower()}", "env.events.push.interval_s=[1000,1000]"])
    env = make_env(cfg)
    policy = load_policy(env, cfg, checkpoint)
    params = dict(cfg.env.rewards["style"].params)
    curve = []
    with torch.inference_mode():
        obs = env.reset()
        for _ in range(steps):
            obs, *_ = env.step(policy(obs))
            curve.append(float(mdp.style_cluster_agreement(env, after_step=True, **params).mean()))
    return curve


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--checkpoint", required=True)
    a.add_argument("--gaits", default="bound,pace,trot", help="comma-separated gaits, each a pair of rollouts")
    a.add_argument("--steps", type=int, default=75)
    a.add_argument("--num-envs", type=int, default=24)
    a.add_argument("--out", default=str(HERE / "history_start_probe.json"))
    args = a.parse_args(argv)
    sys.path.insert(0, str(HERE.parents[1]))
    out = {"checkpoint": args.checkpoint, "num_envs": args.num_envs, "steps": args.steps, "gaits": {},
           "command": "python experiments/latent/history_start_probe.py " + " ".join(sys.argv[1:] if argv is None else argv)}
    for gait in args.gaits.split(","):
        curves = {key: reward_curve(args.checkpoint, gait, history, args.steps, args.num_envs)
                  for key, history in (("with_history", True), ("without_history", False))}
        out["gaits"][gait] = curves
        for key, c in curves.items():
            print(f"{gait:6s} {key:16s} steps 1/6/12/18/24/36/50/last: "
                  + " ".join(f"{c[i]:.2f}" for i in (0, 5, 11, 17, 23, 35, 49, len(c) - 1)))
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
