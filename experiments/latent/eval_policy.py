"""Score a latent-style-go1 policy: for each gait, commanded codes from that gait's cluster.

    python experiments/latent/eval_policy.py --checkpoint model_N.pt --out policy_eval.json \
        [--num-envs 768] [--steps 500] [--device cuda] [--settle 2.0]

One batch of worlds with ``env.commands.forced_style=split``: world b is commanded codes drawn from
the code library of gait b mod 3 (the encoder's codes of that gait's MIMOC windows), resampled every
``library_hold_s``, while velocity commands are resampled as in training. Every world runs ``--steps``
policy steps from a reset; its foot contacts after ``--settle`` s go to the foot-contact gait
classifier (``tools/latent/gait_classifier.py``, fit on the MIMOC data, stored in the style file).
A world counts as recognizing its gait when the majority (> 50 %) of its 1 s windows are classified
as that gait and it never fell. Velocity error: mean |v_cmd,xy - v_xy| (m/s) over steps at least 1 s
after a command change, worlds that fell excluded from the steps after the fall.

Output (flat JSON): ``gait_recognition_rate/<gait>``, ``vel_error_mps`` (all gaits),
``vel_error_mps/<gait>``, ``yaw_rate_error_radps``, ``fall_rate/<gait>``, ``style_agreement/<gait>``
(mean encoder agreement with the held code), ``style_agreement_stepping/<gait>`` (the same times
the stepping share: the task's style reward from 2026-12-17 to session 33),
``style_cluster_agreement/<gait>`` (the best code of the gait's library, gated: the reward since
session 33), ``motion_distance/<gait>`` (mean distance of full windows to the nearest decoded window
of the gait's library, ``LatentStyleCommand.style_motion_distance``; the data's own: 0.46-1.0),
``style_reward/<gait>`` (the task's style term as configured, unweighted: since session 35 the gated
cluster agreement times the closeness to the decoded motion),
``confusion/<gait>/<classified>`` (share of windows), and the settings. Why windows are "none": ``stepping_share/<gait>`` (windows in
which every foot lifts and lands), ``outside_radius/<gait>`` (stepping windows beyond every gait's
acceptance radius), ``duty_factor/<gait>/<foot>`` (share of steps in contact), and
``contact_features/<gait>/<feature>`` (the classifier's pairing correlations, mean over stepping windows,
beside the data's centroids in ``classifier_centroids/<gait>/<feature>``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--checkpoint", required=True)
    a.add_argument("--task", default="latent-style-go1", help="the task the checkpoint trained on")
    a.add_argument("--out", required=True)
    a.add_argument("--num-envs", type=int, default=768)
    a.add_argument("--steps", type=int, default=500)
    a.add_argument("--settle", type=float, default=2.0, help="s of each rollout ignored by the classifier")
    a.add_argument("--device", default="auto")
    a.add_argument("--seed", type=int, default=123)
    a.add_argument("overrides", nargs="*", help="extra key=value task overrides")
    args = a.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from legged_lab.runner import load_policy, load_run_cfg, make_env
    from tasks.latent_style import mdp
    from tools.latent.gait_classifier import FEATURES, GaitClassifier, contact_features

    t0 = time.time()
    cfg = load_run_cfg([f"task={args.task}", f"env.num_envs={args.num_envs}", f"device={args.device}",
                        f"seed={args.seed}", "env.commands.forced_style=split",
                        # every evaluated episode starts from the usual reset, never inside a gait of the data
                        "env.commands.start_from_data=0.0", *args.overrides])
    env = make_env(cfg)
    policy = load_policy(env, cfg, args.checkpoint)
    style = env.command.model
    if style.classifier_dict is None:
        raise SystemExit(f"{cfg.env.commands.style_file}: style file has no gait classifier")
    clf = GaitClassifier.from_dict(style.classifier_dict).to(env.device)
    gaits = style.gait_names
    if abs(clf.dt - env.dt) > 1e-9:
        raise SystemExit(f"classifier rate {clf.dt} s differs from the env's control dt {env.dt} s")

    n, L, dev = env.num_envs, args.steps, env.device
    settle = int(round(args.settle / env.dt))
    if L - settle < clf.window:
        raise SystemExit(f"--steps {L}: need at least {settle + clf.window} (settle + classifier window)")
    contacts = torch.zeros(n, L - settle, 4, dtype=torch.bool, device=dev)
    fell = torch.zeros(n, dtype=torch.bool, device=dev)
    lin_sum = torch.zeros(n, device=dev)
    ang_sum = torch.zeros(n, device=dev)
    cnt = torch.zeros(n, device=dev)
    agree_sum = torch.zeros(n, device=dev)
    gated_sum = torch.zeros(n, device=dev)
    cluster_sum = torch.zeros(n, device=dev)
    reward_sum = torch.zeros(n, device=dev)
    motion_sum = torch.zeros(n, device=dev)
    full_cnt = torch.zeros(n, device=dev)
    style_term = cfg.env.rewards["style"]
    contact = style.feature_slice("foot_contact")
    since = torch.zeros(n, device=dev)
    world_gait = env.command.gait.clone()
    with torch.inference_mode():
        obs = env.reset()
        for t in range(L):
            previous = env.command.command.clone()
            obs, _, done, _ = env.step(policy(obs))
            fell |= done & env.terminations.terminated
            if t >= settle:
                contacts[:, t - settle] = env.feet_contact
            # After the step: the stored window is the one this step's style reward scored.
            window, full = mdp.scored_window(env, after_step=True)
            agree = mdp.style_agreement(env, after_step=True)
            agree_sum += agree
            gated_sum += agree * mdp.stepping_share(window, contact)
            cluster_sum += mdp.style_cluster_agreement(env, stepping_gate=True, after_step=True)
            reward_sum += style_term.func(env, **style_term.params, after_step=True)
            motion_sum += env.command.style_motion_distance(window) * full
            full_cnt += full
            changed = (env.command.command != previous).any(-1) | done
            since = torch.where(changed, torch.zeros_like(since), since + env.dt)
            valid = (since >= 1.0) & ~fell
            lin_sum += (env.command.command[:, :2] - env.base_lin_vel_b[:, :2]).norm(dim=-1) * valid
            ang_sum += (env.command.command[:, 2] - env.base_ang_vel_b[:, 2]).abs() * valid
            cnt += valid
    label, share = clf.classify_rollout(contacts.float())
    windows = contacts.float().unfold(1, clf.window, max(1, clf.window // 4)).permute(0, 1, 3, 2)  # (n, nW, T, 4)
    n_windows = windows.shape[1]
    features, stepping = contact_features(windows.reshape(-1, clf.window, 4), clf.dt)
    features, stepping = features.view(n, n_windows, -1), stepping.view(n, n_windows)
    unlabelled = (clf.predict(windows.reshape(-1, clf.window, 4)) < 0).view(n, n_windows)
    res: dict = {"task": cfg.task, "checkpoint": str(args.checkpoint), "num_envs": n, "steps": L,
                 "rollout_s": L * env.dt, "settle_s": args.settle, "device": str(dev), "gaits": gaits,
                 "seed": args.seed, "overrides": list(args.overrides),
                 "gpu": torch.cuda.get_device_name(dev) if dev.type == "cuda" else ""}
    clf_idx = {g: clf.names.index(g) for g in gaits}
    for gi, g in enumerate(gaits):
        w = world_gait == gi
        k = w.float().sum().clamp_min(1)
        ok = (label == clf_idx[g]) & ~fell
        res[f"gait_recognition_rate/{g}"] = float((ok & w).float().sum() / k)
        res[f"fall_rate/{g}"] = float((fell & w).float().sum() / k)
        # The style scores average over the steps whose window the reward scores (a full window of
        # the current episode; until session 40 over all steps, which read ~5 % low).
        scored = (full_cnt * w).sum().clamp_min(1)
        res[f"vel_error_mps/{g}"] = float((lin_sum * w).sum() / (cnt * w).sum().clamp_min(1))
        res[f"style_agreement/{g}"] = float((agree_sum * w).sum() / scored)
        res[f"style_agreement_stepping/{g}"] = float((gated_sum * w).sum() / scored)
        res[f"style_cluster_agreement/{g}"] = float((cluster_sum * w).sum() / scored)
        res[f"style_reward/{g}"] = float((reward_sum * w).sum() / scored)
        res[f"motion_distance/{g}"] = float((motion_sum * w).sum() / scored)
        for ci, c in enumerate(clf.names):
            res[f"confusion/{g}/{c}"] = float((share[:, ci] * w).sum() / k)
        res[f"confusion/{g}/none"] = float(((1 - share.sum(-1)) * w).sum() / k)
        stepping_w = stepping & w[:, None]
        res[f"stepping_share/{g}"] = float(stepping_w.float().sum() / (k * n_windows))
        res[f"outside_radius/{g}"] = float((unlabelled & stepping_w).float().sum() / stepping_w.float().sum().clamp_min(1))
        for fi, name in enumerate(FEATURES):
            res[f"contact_features/{g}/{name}"] = float((features[..., fi] * stepping_w).sum()
                                                        / stepping_w.float().sum().clamp_min(1))
            res[f"classifier_centroids/{g}/{name}"] = float(clf.centroids[clf_idx[g], fi])
        for fi, foot in enumerate(("FR", "FL", "RR", "RL")):
            res[f"duty_factor/{g}/{foot}"] = float((contacts[..., fi].float().mean(1) * w).sum() / k)
    res["vel_error_mps"] = float(lin_sum.sum() / cnt.sum().clamp_min(1))
    res["yaw_rate_error_radps"] = float(ang_sum.sum() / cnt.sum().clamp_min(1))
    res["gait_recognition_rate_min"] = min(res[f"gait_recognition_rate/{g}"] for g in gaits)
    res["eval_wall_s"] = time.time() - t0
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=1))
    detail = ("confusion", "contact_features", "classifier_centroids", "duty_factor")
    print(json.dumps({k: v for k, v in res.items() if not k.startswith(detail)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
