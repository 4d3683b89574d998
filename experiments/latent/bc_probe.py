"""Can latent-style-go1's action space make the MIMOC pace, and does a supervised pull toward the data teach it?

    python -m tools.reference robot=go1 gait=G duration=60 seed=0 out=out/reference/go1_G_seed0_60s quiet=1  # G = pace, trot, bound
    python experiments/latent/bc_probe.py --checkpoint CKPT --out bc_probe.json [--bc-gaits pace] [--epochs 30]

The reference generator logs the motor torques its controller applied (100 Hz, zero-order hold); the
task's policy commands PD joint targets at 50 Hz (``q_target = default + action_scale * action``,
``tau = kp (q_target - q) - kd qd``). The action that gives the logged torque at a logged state is
``(q + (tau + kd qd) / kp - default) / action_scale``, averaged over the two log rows of a policy step.
Three parts:

- **labels**: those actions per gait: their size, and the share beyond the task's action clip.
- **replay**: worlds set to logged states (exact qpos/qvel) and driven open loop by the labels for
  ``--horizon`` steps: joint error against the log, contact agreement with the log, and what the gait
  classifier makes of the replayed contacts. This says whether the PD action space at 50 Hz can
  express each gait at all (open loop, so it diverges eventually).
- **bc**: the checkpoint's actor trained by regression on the labels of ``--bc-gaits`` (observations
  built by the env from the logged states, the commanded code drawn from the gait's code library,
  the previous label as the last action), with an anchor loss that keeps its outputs on its own
  rollouts under the other gaits' codes; then scored by ``eval_policy.py`` as any checkpoint is.

Nothing here is used in training; it measures a lever (a supervised term beside PPO) before a GPU run.
The gait labels are used as the task uses them: they pick which code library a world's codes come from.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from imitation import (  # noqa: E402  (the sibling module beside this script)
    add_fit_arguments,
    evaluate,
    fit_actor,
    load_actor,
    log_rows_per_step,
    own_rollouts,
    pd_action,
    pd_constants,
    save_with_actor,
)


def action_labels(raw: dict, kp: torch.Tensor, kd: torch.Tensor, default: torch.Tensor, scale: float,
                  rows_per_step: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(K, J) PD-target actions of each policy step of a 100 Hz log, and (K,) bool: the step and the
    one before it lie in one episode (a fall starts a new one)."""
    q = torch.as_tensor(raw["joint_pos"], dtype=torch.float32)
    qd = torch.as_tensor(raw["joint_vel"], dtype=torch.float32)
    tau = torch.as_tensor(raw["joint_torque"], dtype=torch.float32)
    action = pd_action(q, qd, tau, kp, kd, default, scale)  # (R, J) the action that gives tau at that row
    K = len(q) // rows_per_step
    action = action[: K * rows_per_step].view(K, rows_per_step, -1).mean(1)
    ep = torch.as_tensor(raw["episode"][: K * rows_per_step : rows_per_step])
    ep_end = torch.as_tensor(raw["episode"][rows_per_step - 1 : K * rows_per_step : rows_per_step])
    same = torch.zeros(K, dtype=torch.bool)
    same[1:] = (ep[1:] == ep[:-1]) & (ep_end[1:] == ep[1:])
    return action, same


def set_states(env, raw: dict, rows: np.ndarray, last_action: torch.Tensor) -> None:
    """Every world takes the logged qpos/qvel of its row (base x, y kept: each world's own origin)."""
    qpos = torch.as_tensor(raw["qpos"][rows], dtype=torch.float32, device=env.device)
    qvel = torch.as_tensor(raw["qvel"][rows], dtype=torch.float32, device=env.device)
    b = env.base_qpos_adr
    qpos[:, b : b + 2] = env.sim.qpos[:, b : b + 2]
    env.sim.qpos.copy_(qpos)
    env.sim.qvel.copy_(qvel)
    env.actions.copy_(last_action)
    env.last_actions.copy_(last_action)
    env.sim.forward()
    env.update_state(contacts=False)


def replay(env, raw: dict, labels: torch.Tensor, same: torch.Tensor, rps: int, horizon: int, rng, clf,
           gait: str) -> dict:
    """Worlds set to logged states of ``gait`` and driven open loop by ``labels`` for ``horizon`` steps
    (``rps`` log rows a step): joint error and contact agreement with the log, and the classifier's verdict."""
    n = env.num_envs
    run = np.convolve(same.numpy(), np.ones(horizon + 1, dtype=int), "valid") == horizon + 1  # steps k..k+horizon in one episode
    starts = rng.choice(np.flatnonzero(run), size=n, replace=len(np.flatnonzero(run)) < n)
    env.reset()
    set_states(env, raw, starts * rps, labels[starts - 1].to(env.device))
    contacts, err, fell = [], [], torch.zeros(n, dtype=torch.bool)
    logged_contact = torch.as_tensor(raw["foot_contact"], dtype=torch.bool)
    logged_q = torch.as_tensor(raw["joint_pos"], dtype=torch.float32)
    with torch.inference_mode():
        for h in range(horizon):
            _, _, done, _ = env.step(labels[starts + h].to(env.device))
            fell |= done.cpu()
            row = (starts + h + 1) * rps
            err.append((env.joint_pos.cpu() - logged_q[row]).pow(2).mean(-1).sqrt())
            contacts.append((env.feet_contact.cpu(), logged_contact[row]))
    err = torch.stack(err, 1)  # (n, H)
    match = torch.stack([(c == lc).float().mean(-1) for c, lc in contacts], 1)
    sim_contacts = torch.stack([c for c, _ in contacts], 1).float()  # (n, H, 4)
    log_contacts = torch.stack([lc for _, lc in contacts], 1).float()
    w = clf.window
    label_sim = clf.predict(sim_contacts[:, -w:]).cpu()
    label_log = clf.predict(log_contacts[:, -w:]).cpu()
    gi = clf.names.index(gait)
    at = {f"{s:g}s": int(round(s / env.dt)) - 1 for s in (0.1, 0.2, 0.5, 1.0) if round(s / env.dt) <= horizon}
    return {"worlds": n, "horizon_steps": horizon, "fell": float(fell.float().mean()),
            **{f"joint_rmse_rad/{k}": float(err[:, i].median()) for k, i in at.items()},
            "contact_match": float(match.mean()),
            "contact_match/first_0.2s": float(match[:, : at.get("0.2s", 9) + 1].mean()),
            f"classified_as_{gait}/replay": float(((label_sim == gi) & ~fell).float().mean()),
            f"classified_as_{gait}/log": float((label_log == gi).float().mean()),
            "classified/replay": {c: float((label_sim == i).float().mean()) for i, c in enumerate(clf.names)}}


def bc_observations(env, raw: dict, labels: torch.Tensor, rows_k: np.ndarray, rps: int, gait_index: int) -> torch.Tensor:
    """(len(rows_k), obs_dim) the policy group at the logged states of steps ``rows_k`` (``rps`` log rows
    a step), built by the env itself, in batches."""
    out, n = [], env.num_envs
    model = env.command.model
    cmd = torch.as_tensor(raw["command"], dtype=torch.float32)
    for i in range(0, len(rows_k), n):
        k = rows_k[i : i + n]
        pad = np.concatenate([k, np.full(n - len(k), k[-1])])
        set_states(env, raw, pad * rps, labels[pad - 1].to(env.device))
        env.command.command.copy_(cmd[pad * rps].to(env.device))
        env.command.style.copy_(model.sample_library(torch.full((n,), gait_index, device=env.device)))
        out.append(env.observations.compute()["policy"][: len(k)].clone())
    return torch.cat(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--raw", default="out/reference/go1_{gait}_seed0_60s.npz", help="reference logs, {gait} filled in")
    p.add_argument("--out", required=True)
    p.add_argument("--num-envs", type=int, default=48)
    p.add_argument("--horizon", type=int, default=50, help="open-loop replay steps (policy steps)")
    p.add_argument("--bc-gaits", default="pace", help="comma list of gaits whose labels the actor regresses on")
    p.add_argument("--save", default=None, help="path of the fine-tuned checkpoint (default: beside --out)")
    add_fit_arguments(p, 30, 1e-4)
    a = p.parse_args(argv)
    root = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(root))
    from legged_lab.runner import load_run_cfg, make_env
    from tools.latent.gait_classifier import GaitClassifier

    t0 = time.time()
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    cfg = load_run_cfg(["task=latent-style-go1", f"env.num_envs={a.num_envs}", "device=cpu", f"seed={a.seed}",
                        "env.commands.forced_style=split", "env.commands.start_from_data=0.0",
                        "env.observations.policy.noise=false"])
    env = make_env(cfg)
    style = env.command.model
    clf = GaitClassifier.from_dict(style.classifier_dict)
    kp, kd, default, scale = pd_constants(env)
    res: dict = {"checkpoint": a.checkpoint, "raw": a.raw, "kp": kp.tolist(), "kd": kd.tolist(),
                 "action_scale": scale, "action_clip": cfg.env.actions.clip, "labels": {}, "replay": {}}
    raws, labels = {}, {}
    for g in style.gait_names:
        path = Path(a.raw.format(gait=g))
        if not path.exists():
            raise SystemExit(f"{path}: reference log not found; make it with: python -m tools.reference robot=go1 "
                             f"gait={g} duration=60 seed=0 out={path.with_suffix('')} quiet=1")
        with np.load(path) as z:
            raws[g] = {k: z[k] for k in ("time", "joint_pos", "joint_vel", "joint_torque", "episode", "qpos", "qvel",
                                         "foot_contact", "command")}
        rps = log_rows_per_step(env, raws[g])
        lab, same = action_labels(raws[g], kp, kd, default, scale, rps)
        labels[g] = (lab, same)
        res["labels"][g] = {"steps": int(same.sum()), "abs_mean": float(lab.abs().mean()),
                            "abs_p99": float(lab.abs().quantile(0.99)),
                            "beyond_clip": float((lab.abs() > cfg.env.actions.clip).float().mean())}
        res["replay"][g] = replay(env, raws[g], lab, same, rps, a.horizon, rng, clf, g)
        print(g, json.dumps(res["replay"][g]), file=sys.stderr)

    # --- bc: regression on the labels of --bc-gaits, anchored on the policy's own rollouts ------------
    runner, actor, original = load_actor(env, cfg, a.checkpoint)
    bc_gaits = [g.strip() for g in a.bc_gaits.split(",") if g.strip()]
    obs_bc, act_bc = [], []
    for g in bc_gaits:
        lab, same = labels[g]
        k = np.flatnonzero(same.numpy())
        obs_bc.append(bc_observations(env, raws[g], lab, k, log_rows_per_step(env, raws[g]), style.gait_names.index(g)))
        act_bc.append(lab[k])
    obs_bc, act_bc = torch.cat(obs_bc), torch.cat(act_bc)
    keep = torch.as_tensor([style.gait_names[int(gi)] not in bc_gaits for gi in env.command.gait])
    obs_anchor, _ = own_rollouts(env, runner.get_inference_policy("cpu"), a.anchor_steps, keep)
    fit = fit_actor(actor, obs_bc, act_bc, obs_anchor, a.anchor_weight, a.epochs, a.lr, reference=original)
    save = Path(a.save) if a.save else Path(a.out).with_suffix(".pt")
    save_with_actor(torch.load(a.checkpoint, map_location="cpu", weights_only=False), actor, save)
    res["bc"] = {"gaits": bc_gaits, "anchor_samples": len(obs_anchor), "epochs": a.epochs, "lr": a.lr,
                 "anchor_weight": a.anchor_weight, **fit, "checkpoint": str(save)}
    print(json.dumps(res["bc"]), file=sys.stderr)
    res["bc_eval"] = evaluate(save, Path(a.out).with_name(Path(a.out).stem + "_eval.json"), a.eval_envs, a.eval_steps)
    res["wall_s"] = time.time() - t0
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(json.dumps({"replay": res["replay"], "bc": res["bc"], "bc_eval": res["bc_eval"]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
