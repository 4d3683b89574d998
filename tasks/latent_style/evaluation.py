"""Scores of a latent-style-go1 policy: the gait under each gait's codes, and gait switches.

``evaluate_policy``: one batch of worlds with ``env.commands.forced_style=split``: world b is commanded
codes drawn from the code library of gait b mod 3 (the encoder's codes of that gait's MIMOC windows),
resampled every ``library_hold_s``, while velocity commands are resampled as in training. Every world
runs ``steps`` policy steps from a reset (never inside a gait of the data); its foot contacts after
``settle_s`` go to the foot-contact gait classifier (``tools.latent.GaitClassifier``, fit on the MIMOC
data, stored in the style file). A world counts as recognizing its gait when the majority (> 50 %) of
its 1 s windows are classified as that gait and it never fell. Velocity error: mean |v_cmd,xy - v_xy|
(m/s) over steps at least 1 s after a command change, worlds that fell excluded from the steps after
the fall.

Its result (flat dict): ``gait_recognition_rate/<gait>``, ``vel_error_mps`` (all gaits),
``vel_error_mps/<gait>``, ``yaw_rate_error_radps``, ``fall_rate/<gait>``, ``style_agreement/<gait>``
(mean encoder agreement with the held code), ``style_agreement_stepping/<gait>`` (the same times the
stepping share), ``style_cluster_agreement/<gait>`` (the best code of the gait's library, gated by
stepping), ``motion_distance/<gait>`` (mean distance of full windows to the nearest decoded window of
the gait's library, ``LatentStyleCommand.style_motion_distance``; the data's own: 0.46-1.0),
``style_reward/<gait>`` (the task's style term as configured, unweighted), ``confusion/<gait>/<classified>``
(share of windows), and the settings. Why windows are "none": ``stepping_share/<gait>`` (windows in
which every foot lifts and lands), ``outside_radius/<gait>`` (stepping windows beyond every gait's
acceptance radius), ``duty_factor/<gait>/<foot>`` (share of steps in contact), and
``contact_features/<gait>/<feature>`` (the classifier's pairing correlations, mean over stepping
windows, beside the data's centroids in ``classifier_centroids/<gait>/<feature>``). The style scores
average over the steps whose window the reward scores (a full window of the current episode).

``evaluate_switch``: all worlds get the same style schedule (``env.commands.forced_style``, the override
``play`` takes) and a fixed forward command, pushes off. For each segment, the 1 s contact windows that
start at least ``settle_s`` after the switch and end before the next one go to the gait classifier.
"""

from __future__ import annotations

import torch

from legged_lab.runner import load_policy, load_run_cfg, make_env
from tasks.latent_style import mdp
from tasks.latent_style.command import parse_schedule
from tools.latent import GAIT_FEATURES, GaitClassifier, contact_features

FEET = ("FR", "FL", "RR", "RL")


def _classifier(env) -> GaitClassifier:
    style = env.command.model
    if style.classifier_dict is None:
        raise ValueError(f"{env.cfg.commands.style_file}: style file has no gait classifier")
    clf = GaitClassifier.from_dict(style.classifier_dict).to(env.device)
    if abs(clf.dt - env.dt) > 1e-9:
        raise ValueError(f"classifier rate {clf.dt} s differs from the env's control dt {env.dt} s")
    return clf


@torch.inference_mode()
def _split_rollout(env, policy, style_term, steps: int, settle: int) -> dict[str, torch.Tensor]:
    """Rolls ``steps`` policy steps from a reset; per-world sums of the scores and the contacts after
    ``settle`` steps, (num_envs, steps - settle, 4) bool."""
    n, dev = env.num_envs, env.device
    sums = {k: torch.zeros(n, device=dev) for k in
            ("lin", "ang", "count", "agree", "gated", "cluster", "reward", "motion", "full")}
    contacts = torch.zeros(n, steps - settle, 4, dtype=torch.bool, device=dev)
    fell = torch.zeros(n, dtype=torch.bool, device=dev)
    contact = env.command.model.feature_slice("foot_contact")
    since = torch.zeros(n, device=dev)
    obs = env.reset()
    for t in range(steps):
        previous = env.command.command.clone()
        obs, _, done, _ = env.step(policy(obs))
        fell |= done & env.terminations.terminated
        if t >= settle:
            contacts[:, t - settle] = env.feet_contact
        # After the step: the stored window is the one this step's style reward scored.
        window, full = mdp.scored_window(env, after_step=True)
        agree = mdp.style_agreement(env, after_step=True)
        sums["agree"] += agree
        sums["gated"] += agree * mdp.stepping_share(window, contact)
        sums["cluster"] += mdp.style_cluster_agreement(env, stepping_gate=True, after_step=True)
        sums["reward"] += style_term.func(env, **style_term.params, after_step=True)
        sums["motion"] += env.command.style_motion_distance(window) * full
        sums["full"] += full
        changed = (env.command.command != previous).any(-1) | done
        since = torch.where(changed, torch.zeros_like(since), since + env.dt)
        valid = (since >= 1.0) & ~fell
        sums["lin"] += (env.command.command[:, :2] - env.base_lin_vel_b[:, :2]).norm(dim=-1) * valid
        sums["ang"] += (env.command.command[:, 2] - env.base_ang_vel_b[:, 2]).abs() * valid
        sums["count"] += valid
    return {**sums, "contacts": contacts, "fell": fell}


def _gait_scores(res: dict, roll: dict, clf: GaitClassifier, gaits: list[str], world_gait: torch.Tensor) -> None:
    """Adds the per-gait scores of a ``_split_rollout`` to ``res``."""
    contacts, fell, n = roll["contacts"], roll["fell"], len(world_gait)
    label, share = clf.classify_rollout(contacts.float())
    windows = contacts.float().unfold(1, clf.window, max(1, clf.window // 4)).permute(0, 1, 3, 2)  # (n, nW, T, 4)
    n_windows = windows.shape[1]
    features, stepping = contact_features(windows.reshape(-1, clf.window, 4), clf.dt)
    features, stepping = features.view(n, n_windows, -1), stepping.view(n, n_windows)
    unlabelled = (clf.predict(windows.reshape(-1, clf.window, 4)) < 0).view(n, n_windows)
    clf_idx = {g: clf.names.index(g) for g in gaits}
    style_keys = {"style_agreement": "agree", "style_agreement_stepping": "gated",
                  "style_cluster_agreement": "cluster", "style_reward": "reward", "motion_distance": "motion"}
    for gi, g in enumerate(gaits):
        w = world_gait == gi
        k = w.float().sum().clamp_min(1)
        ok = (label == clf_idx[g]) & ~fell
        res[f"gait_recognition_rate/{g}"] = float((ok & w).float().sum() / k)
        res[f"fall_rate/{g}"] = float((fell & w).float().sum() / k)
        scored = (roll["full"] * w).sum().clamp_min(1)
        res[f"vel_error_mps/{g}"] = float((roll["lin"] * w).sum() / (roll["count"] * w).sum().clamp_min(1))
        for key, acc in style_keys.items():
            res[f"{key}/{g}"] = float((roll[acc] * w).sum() / scored)
        for ci, c in enumerate(clf.names):
            res[f"confusion/{g}/{c}"] = float((share[:, ci] * w).sum() / k)
        res[f"confusion/{g}/none"] = float(((1 - share.sum(-1)) * w).sum() / k)
        stepping_w = stepping & w[:, None]
        res[f"stepping_share/{g}"] = float(stepping_w.float().sum() / (k * n_windows))
        res[f"outside_radius/{g}"] = float((unlabelled & stepping_w).float().sum() / stepping_w.float().sum().clamp_min(1))
        for fi, name in enumerate(GAIT_FEATURES):
            res[f"contact_features/{g}/{name}"] = float((features[..., fi] * stepping_w).sum()
                                                        / stepping_w.float().sum().clamp_min(1))
            res[f"classifier_centroids/{g}/{name}"] = float(clf.centroids[clf_idx[g], fi])
        for fi, foot in enumerate(FEET):
            res[f"duty_factor/{g}/{foot}"] = float((contacts[..., fi].float().mean(1) * w).sum() / k)


def evaluate_policy(checkpoint: str, task: str = "latent-style-go1", num_envs: int = 768, steps: int = 500,
                    settle_s: float = 2.0, device: str = "auto", seed: int = 123,
                    overrides: list[str] | tuple[str, ...] = ()) -> dict:
    """The module doc's gait scores of the policy in ``checkpoint``; ``overrides`` extra key=value task
    overrides. Raises ``ValueError`` when the style file has no classifier or ``steps`` is too short."""
    cfg = load_run_cfg([f"task={task}", f"env.num_envs={num_envs}", f"device={device}", f"seed={seed}",
                        "env.commands.forced_style=split",
                        # every evaluated episode starts from the usual reset, never inside a gait of the data
                        "env.commands.start_from_data=0.0", *overrides])
    env = make_env(cfg)
    policy = load_policy(env, cfg, checkpoint)
    clf = _classifier(env)
    settle = int(round(settle_s / env.dt))
    if steps - settle < clf.window:
        raise ValueError(f"steps {steps}: need at least {settle + clf.window} (settle + classifier window)")
    world_gait = env.command.gait.clone()
    roll = _split_rollout(env, policy, cfg.env.rewards["style"], steps, settle)
    dev, gaits = env.device, env.command.model.gait_names
    res: dict = {"task": cfg.task, "checkpoint": str(checkpoint), "num_envs": env.num_envs, "steps": steps,
                 "rollout_s": steps * env.dt, "settle_s": settle_s, "device": str(dev), "gaits": gaits,
                 "seed": seed, "overrides": list(overrides),
                 "gpu": torch.cuda.get_device_name(dev) if dev.type == "cuda" else ""}
    _gait_scores(res, roll, clf, gaits, world_gait)
    res["vel_error_mps"] = float(roll["lin"].sum() / roll["count"].sum().clamp_min(1))
    res["yaw_rate_error_radps"] = float(roll["ang"].sum() / roll["count"].sum().clamp_min(1))
    res["gait_recognition_rate_min"] = min(res[f"gait_recognition_rate/{g}"] for g in gaits)
    return res


def evaluate_switch(checkpoint: str, schedule: str = "trot@0;bound@5;pace@10", steps: int = 750,
                    num_envs: int = 32, vx: float = 0.5, settle_s: float = 1.0, device: str = "cpu",
                    seed: int = 7) -> dict:
    """The module doc's style-switch scores: per segment of ``schedule`` the commanded gait, the share
    of windows classified as each gait (and "none"), the worst rollout's own-gait share, and the falls.
    ``vx`` forward command, m/s; ``settle_s`` s after a switch before windows count."""
    overrides = ["task=latent-style-go1", f"env.num_envs={num_envs}", f"device={device}", f"seed={seed}",
                 f"env.commands.forced_style={schedule}", f"env.commands.lin_vel_x=[{vx},{vx}]",
                 "env.commands.lin_vel_y=[0,0]", "env.commands.ang_vel_z=[0,0]", "env.events.push.interval_s=[1000,1000]",
                 f"env.episode_length_s={steps * 0.02 + 1.0}", "env.commands.start_from_data=0.0"]
    cfg = load_run_cfg(overrides)
    env = make_env(cfg)
    policy = load_policy(env, cfg, checkpoint)
    style = env.command.model
    clf = GaitClassifier.from_dict(style.classifier_dict).to(env.device)
    parsed = parse_schedule(schedule, style.gait_names)
    contacts = torch.zeros(env.num_envs, steps, 4, device=env.device)
    fell = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    with torch.inference_mode():
        obs = env.reset()
        for t in range(steps):
            obs, _, done, _ = env.step(policy(obs))
            fell |= done & env.terminations.terminated
            contacts[:, t] = env.feet_contact.float()
    segments = []
    bounds = [t for t, _ in parsed] + [steps * env.dt]
    for i, (t0, g) in enumerate(parsed):
        lo, hi = int(round((t0 + settle_s) / env.dt)), int(round(bounds[i + 1] / env.dt))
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
    return {"schedule": schedule, "vx_mps": vx, "num_envs": env.num_envs, "falls": int(fell.sum()),
            "segments": segments, "checkpoint": str(checkpoint)}
