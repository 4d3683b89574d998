"""Where a policy's windows differ from its commanded gait's data, feature group by feature group.

    python experiments/latent/motion_gap_probe.py --checkpoint CKPT [--out motion_gap_probe.json]

The style reward's motion factor is ``exp(-d / motion_scale)``, ``d`` the distance from the world's
window to the nearest decoded window of the commanded gait's library (``StyleModel.motion_distance``:
each of the six feature groups weighs alike, the contacts normalized with the model's
``feature_weights``). This splits ``d`` into the groups' shares, for the held-out data of every gait
and for the policy's windows under that gait's codes, so that one sees which features of a wrong
motion the distance does not see. It also gives, per set, what the contact classifier reads (duty
factor and the diagonal / lateral / fore-hind pairings of ``tools.latent.gait_classifier``) and the
reward under other ``motion_scale`` values and contact weights (``env.commands.motion_weights=
{foot_contact: W}``), for the policy and for the data alike.

Policy windows: ``style_reward_probe.env_windows`` (24 worlds on the CPU, ``forced_style=split``, seed
3, 260 steps, windows from step 80 on, every 4th step); data: the test set, every 4th start.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent
SCALES = (0.5, 1.0, 2.0, 4.0)
CONTACT_WEIGHTS = (1.0, 2.0, 3.0, 4.0)


@torch.no_grad()
def group_table(m, windows: torch.Tensor, gait: int) -> torch.Tensor:
    """(N, M, groups): each feature group's part of the distance from every window to every decoded
    window of library ``gait`` (its codes of weight > 0); summed over groups it is
    ``StyleModel.library_motion_distance`` (checked below against it)."""
    keep = m.library_weights[gait] > 0
    lib = m.library_motion[gait][keep]  # (M, T, D) normalized
    sq = (m.normalize(windows)[:, None] - lib[None]) ** 2 * m.feature_weight  # (N, M, T, D)
    return torch.stack([part.sum(-1).mean(-1) for part in sq.split(list(m.feature_dims), -1)], -1)


def nearest_parts(table: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(N,) distance to the nearest decoded window and (N, groups) each group's part of it."""
    d = table.sum(-1)  # (N, M)
    return d.min(1).values, table[torch.arange(len(table)), d.argmin(1)]


def contact_summary(m, windows: torch.Tensor) -> dict:
    """Duty factor per foot and the classifier's pairing features, mean over windows."""
    from tools.latent.gait_classifier import contact_features

    down = (windows[:, :, m.feature_slice("foot_contact")] > 0.5).float()  # (N, T, 4)
    feats, _ = contact_features(down, dt=0.02)  # (N, 3); dt does not enter the correlations
    return {"duty_factor": [round(float(v), 3) for v in down.mean((0, 1))],
            "diagonal": float(feats[:, 0].mean()), "lateral": float(feats[:, 1].mean()),
            "fore_hind": float(feats[:, 2].mean())}


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--checkpoint", required=True, help="a latent-style-go1 checkpoint")
    a.add_argument("--style", default=str(HERE / "style_go1.pt"))
    a.add_argument("--out", default=str(HERE / "motion_gap_probe.json"))
    args = a.parse_args(argv)
    sys.path.insert(0, str(HERE.parents[1]))
    sys.path.insert(0, str(HERE))
    from style_reward_probe import data_windows, env_windows

    from tasks.latent_style.mdp import best_code_agreement, stepping_share
    from tools.latent.style import StyleModel

    torch.manual_seed(0)
    m = StyleModel.load(args.style)
    n = 24
    w = env_windows(args.checkpoint, steps=260, settle=80, num_envs=n)
    world_gait = (torch.arange(len(w)) % n) % len(m.gait_names)
    groups = list(m.feature_names)
    out = {"checkpoint": args.checkpoint, "style_file": Path(args.style).name, "feature_groups": groups,
           "motion_scales": list(SCALES), "sets": {}}
    for g, name in enumerate(m.gait_names):
        sets = {f"data_{name}": data_windows(m, HERE / "data" / "test" / f"go1_{name}.npz"),
                f"policy_cmd_{name}": w[world_gait == g]}
        for key, x in sets.items():
            table = group_table(m, x, g)
            dist, parts = nearest_parts(table)
            keep = m.library_weights[g] > 0
            lib_plain = m.library_motion_distance(x)[:, g][:, keep]
            assert torch.allclose(table.sum(-1), lib_plain, rtol=1e-3, atol=1e-3), "group parts do not add up"
            log_probs = torch.log_softmax(m.encode_logits(x), -1)
            agree = best_code_agreement(log_probs, m.library[g][keep].expand(len(x), -1, -1),
                                        torch.ones(len(x), int(keep.sum()), dtype=torch.bool))
            gated = agree * stepping_share(x, m.feature_slice("foot_contact"))
            grid = {}
            for cw in CONTACT_WEIGHTS:
                # the task's own code path (env.commands.motion_weights={foot_contact: cw})
                lib = m.library_motion_distance(x, m.group_weight({"foot_contact": cw}))[:, g]
                d_w = lib[:, keep].min(1).values
                grid[str(cw)] = {str(s): float((gated * torch.exp(-d_w / s)).mean()) for s in SCALES}
            out["sets"][key] = {
                "gait": name, "windows": len(x), "motion_distance": float(dist.mean()),
                "distance_by_group": {k: float(v) for k, v in zip(groups, parts.mean(0))},
                "cluster_agreement_gated": float(gated.mean()),
                "reward_by_motion_scale": grid["1.0"],
                "reward_by_contact_weight_and_motion_scale": grid,
                "contacts": contact_summary(m, x)}
    Path(args.out).write_text(json.dumps(out, indent=1))
    for key, s in out["sets"].items():
        parts = " ".join(f"{k}={v:.2f}" for k, v in s["distance_by_group"].items())
        rew = " ".join(f"{k}:{v:.2f}" for k, v in s["reward_by_motion_scale"].items())
        cw = " ".join(f"x{k}:{v['2.0']:.2f}" for k, v in s["reward_by_contact_weight_and_motion_scale"].items())
        c = s["contacts"]
        print(f"{key:18s} d={s['motion_distance']:.2f} [{parts}] agree={s['cluster_agreement_gated']:.2f} "
              f"reward@scale {rew} duty={c['duty_factor']} diag={c['diagonal']:.2f} lat={c['lateral']:.2f} "
              f"fh={c['fore_hind']:.2f}\n{'':18s} reward at scale 2 by contact weight {cw}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
