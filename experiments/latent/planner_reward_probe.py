"""What a planner world earns when it follows the data exactly: the planned code alone, or its gait's cluster.

    python experiments/latent/planner_reward_probe.py [--out experiments/latent/planner_reward_probe.json]

A planner world of latent-style-go1 gets a new best-of-K code every ``planning_interval_s`` (24
steps, the style window T). The code describes the window that starts at the planning step; the
style reward scores the window that ends at the current step. This script follows each gait's
held-out MIMOC episodes (``data/test``), plans from every 12th state with its command (K=8, seed 0),
and scores the data's own windows ending ``lag`` steps after the plan (lag 0, 6, 12, 18, 23) with:

- ``planned_code``: agreement with the planned code alone (the reward of planner worlds to session 35,
  ``best_code_agreement`` over one candidate), and ``planned_motion_distance``: distance to the
  planned code's decoded window;
- ``planned_gait_reward``: the task's style reward since session 35, whose cluster for a planner world is
  the library of the gait its code decodes to (``StyleModel.gait_of``): gated cluster agreement times
  ``exp(-d / motion_scale)``, ``d`` the distance to the nearest decoded window of that library.

It also reports how often ``gait_of`` of the plan is the data's gait (every 6th state). Medians over
the plans (``*_median``) and the share of plans of each gait (``planned_gait_share``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
LAGS = (0, 6, 12, 18, 23)


@torch.no_grad()
def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--out", default=str(HERE / "planner_reward_probe.json"))
    a.add_argument("--style", default=str(HERE / "style_go1.pt"))
    a.add_argument("--k", type=int, default=8)
    args = a.parse_args(argv)
    sys.path.insert(0, str(HERE.parents[1]))
    from legged_lab.runner import load_run_cfg
    from tasks.latent_style.mdp import best_code_agreement, stepping_share
    from tools.latent.data import load_episodes
    from tools.latent.style import StyleModel

    scale = load_run_cfg(["task=latent-style-go1"]).env.rewards["style"].params["motion_scale"]
    m = StyleModel.load(args.style)
    T, G = m.T, len(m.gait_names)
    contact = m.feature_slice("foot_contact")
    result: dict = {"style_file": Path(args.style).name, "k": args.k, "motion_scale": scale, "lags": list(LAGS), "gaits": {}}
    for g in m.gait_names:
        torch.manual_seed(0)
        eps = load_episodes(str(HERE / "data" / "test" / f"go1_{g}.npz"), ",".join(m.feature_names), None, "command")
        states = torch.as_tensor(np.concatenate([f[::6] for f in eps.feats])).float()
        commands = torch.as_tensor(np.concatenate([c[::6] for c in eps.commands])).float()
        share = torch.bincount(m.gait_of(m.plan(states, commands, K=args.k)), minlength=G).float() / len(states)
        scores = {k: {lag: [] for lag in LAGS} for k in ("planned_code", "planned_motion_distance", "planned_gait_reward")}
        for f, c in zip(eps.feats, eps.commands):
            f, c = torch.as_tensor(f).float(), torch.as_tensor(c).float()
            plan_at = list(range(T, len(f) - T, 12))
            if not plan_at:
                continue
            code = m.plan(f[plan_at], c[plan_at], K=args.k)  # (P, n_codes, n_classes)
            decoded = m.decode(code)
            gait = m.gait_of(code)  # (P,)
            for lag in LAGS:
                w = torch.stack([f[t + lag - T + 1 : t + lag + 1] for t in plan_at])  # (P, T, D)
                log_probs = torch.log_softmax(m.encode_logits(w), -1)
                one = torch.ones(len(w), 1, dtype=torch.bool)
                planned = best_code_agreement(log_probs, code.argmax(-1)[:, None], one)
                library, valid = m.library[gait], m.library_weights[gait] > 0
                cluster = best_code_agreement(log_probs, library, valid) * stepping_share(w, contact)
                per_code = m.library_motion_distance(w)[torch.arange(len(w)), gait].masked_fill(~valid, float("inf"))
                reward = cluster * torch.exp(-per_code.min(-1).values / scale)
                scores["planned_code"][lag] += planned.tolist()
                scores["planned_motion_distance"][lag] += m.motion_distance(w, decoded).tolist()
                scores["planned_gait_reward"][lag] += reward.tolist()
        result["gaits"][g] = {
            "plans": len(scores["planned_code"][LAGS[0]]),
            "planned_gait_share": {h: round(float(share[i]), 4) for i, h in enumerate(m.gait_names)},
            **{f"{k}_median": {lag: round(statistics.median(v), 4) for lag, v in per_lag.items()}
               for k, per_lag in scores.items()},
        }
    Path(args.out).write_text(json.dumps(result, indent=1))
    for g, r in result["gaits"].items():
        print(g, r["planned_gait_share"], {k: r[k] for k in r if k.endswith("_median")})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
