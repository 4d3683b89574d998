"""Style switches during a rollout: does the gait follow the commanded style's gait segment by segment?

    python experiments/latent/switch_eval.py --checkpoint gpu_results/latent_style_go1.pt \
        [--schedule "trot@0;bound@5;pace@10"] [--steps 750] [--num-envs 32] [--vx 0.5] [--device cpu]

All worlds get the same schedule (``env.commands.forced_style``, the same override ``play`` takes) and a
fixed forward command; pushes are off. For each segment, the 1 s contact windows that start at least
``--settle`` s after the switch and end before the next one go to the foot-contact gait classifier.
Writes ``switch_eval.json`` beside this file: per segment the commanded gait and the share of windows
classified as each gait (and "none"), plus the fall count.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--checkpoint", required=True)
    a.add_argument("--schedule", default="trot@0;bound@5;pace@10")
    a.add_argument("--steps", type=int, default=750)
    a.add_argument("--num-envs", type=int, default=32)
    a.add_argument("--vx", type=float, default=0.5, help="forward command, m/s")
    a.add_argument("--settle", type=float, default=1.0, help="s after a switch before windows count")
    a.add_argument("--device", default="cpu")
    a.add_argument("--seed", type=int, default=7)
    a.add_argument("--out", default=str(HERE / "switch_eval.json"))
    args = a.parse_args(argv)
    sys.path.insert(0, str(HERE.parents[1]))
    from legged_lab.runner import load_policy, load_run_cfg, make_env
    from tasks.latent_style.command import parse_schedule
    from tools.latent.gait_classifier import GaitClassifier

    overrides = ["task=latent-style-go1", f"env.num_envs={args.num_envs}", f"device={args.device}", f"seed={args.seed}",
                 f"env.commands.forced_style={args.schedule}", f"env.commands.lin_vel_x=[{args.vx},{args.vx}]",
                 "env.commands.lin_vel_y=[0,0]", "env.commands.ang_vel_z=[0,0]", "env.events.push.interval_s=[1000,1000]",
                 f"env.episode_length_s={args.steps * 0.02 + 1.0}", "env.commands.start_from_data=0.0"]
    cfg = load_run_cfg(overrides)
    env = make_env(cfg)
    policy = load_policy(env, cfg, args.checkpoint)
    style = env.command.model
    clf = GaitClassifier.from_dict(style.classifier_dict).to(env.device)
    schedule = parse_schedule(args.schedule, style.gait_names)
    contacts = torch.zeros(env.num_envs, args.steps, 4, device=env.device)
    fell = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    with torch.inference_mode():
        obs = env.reset()
        for t in range(args.steps):
            obs, _, done, _ = env.step(policy(obs))
            fell |= done & env.terminations.terminated
            contacts[:, t] = env.feet_contact.float()
    segments = []
    bounds = [t for t, _ in schedule] + [args.steps * env.dt]
    for i, (t0, g) in enumerate(schedule):
        lo, hi = int(round((t0 + args.settle) / env.dt)), int(round(bounds[i + 1] / env.dt))
        name = "planner" if g < 0 else style.gait_names[g]
        seg = {"gait": name, "from_s": t0, "to_s": bounds[i + 1]}
        if hi - lo >= clf.window:
            _, share = clf.classify_rollout(contacts[~fell, lo:hi]) if (~fell).any() else (None, None)
            if share is not None:
                seg.update({c: float(share[:, j].mean()) for j, c in enumerate(clf.names)})
                seg["none"] = float(1 - share.sum(-1).mean())
                if name in clf.names:  # the worst rollout, which a mean over many worlds would hide
                    seg["own_gait_share_min"] = float(share[:, clf.names.index(name)].min())
        segments.append(seg)
    res = {"schedule": args.schedule, "vx_mps": args.vx, "num_envs": env.num_envs, "falls": int(fell.sum()),
           "segments": segments, "checkpoint": str(args.checkpoint),
           "command": "python experiments/latent/switch_eval.py " + " ".join(argv if argv is not None else sys.argv[1:])}
    Path(args.out).write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
