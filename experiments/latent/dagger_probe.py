"""DAgger with the MIMOC reference controller as the expert, in latent-style-go1 itself, under one gait's codes.

    python experiments/latent/dagger_probe.py --checkpoint CKPT --out dagger_probe.json [--gait pace] \
        [--num-envs 16] [--rounds 6] [--steps 250]

bc_probe.py showed that the task's PD actions at 50 Hz replay the reference controller's pace open
loop, and that regressing the actor on the logged pace alone does not pace closed loop (the states
drift off the 60 s log). DAgger labels the states the learner itself visits: every world of the env
has its own reference controller (``tools.reference``, convex MPC + whole-body inverse dynamics, the
gait's contact schedule from its own clock, reset with the world), which reads the world's state
each policy step and gives its torques; ``imitation.pd_action`` turns them into the task's action.
Round r executes the expert's action in each world with probability ``beta_r`` (1.0, then halved
each round for ``--expert-rounds``; then 0) and the learner's otherwise, adds (observation, expert action) to the
data set, and refits the actor on all of it, anchored to the checkpoint's outputs on the learner's
own rollouts under the other gaits' codes (aggregated over the rounds too: an anchor on the
checkpoint's rollouts alone kept those outputs within 0.002 there and still let bound and trot fall
75 % and 62 % in ``eval_policy.py``, ``dagger_probe_fixed_anchor_s44.json``). Every round's actor is
saved (``OUT_roundR.pt``). Round 0 (beta 1) is the expert alone driving the env through the PD
law: its gait score says whether the expert itself paces in the task. Each round reports falls,
the gait classifier's verdict and the velocity error of what was executed; the final actor is scored
by ``eval_policy.py``.

A probe, not part of training: it asks whether an imitation term beside PPO can reach the pace that
PPO has not found (experiments/latent/README.md, sessions 40-44).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from imitation import (  # noqa: E402  (the sibling module beside this script)
    add_fit_arguments,
    evaluate,
    fit_actor,
    load_actor,
    own_rollouts,
    pd_action,
    pd_constants,
    save_with_actor,
)


class Experts:
    """One reference controller per world, each with its own MjData to read that world's state."""

    def __init__(self, env, gait: str, robot_name: str = "go1"):
        from legged_lab.robots import get_robot
        from legged_lab.sim.scene import SceneCfg, build_model
        from tools.reference.__main__ import WBC_DEFAULT
        from tools.reference.controller import ControllerCfg, ReferenceController
        from tools.reference.gait import get_gait

        robot = get_robot(robot_name)
        self.model = build_model(robot, SceneCfg(timestep=env.cfg.scene.timestep))
        cfg = ControllerCfg()
        cfg.wbc.mode = WBC_DEFAULT.get((robot_name, gait), cfg.wbc.mode)
        self.data = [mujoco.MjData(self.model) for _ in range(env.num_envs)]
        self.ctrl = [ReferenceController(self.model, robot, get_gait(gait), cfg, control_dt=env.dt)
                     for _ in range(env.num_envs)]
        self.clock = np.zeros(env.num_envs)
        self.dt, self.num_joints = env.dt, env.num_actions
        self.sync_grid, self.sync_after = 16, 3
        """Candidate phases of the clock sync per cycle; steps the plan must be wrong before it moves."""
        self.wrong_for = np.zeros(env.num_envs, dtype=np.int64)
        if self.model.nq != env.sim.qpos.shape[1] or self.model.nv != env.sim.qvel.shape[1]:
            raise SystemExit(f"expert model nq/nv {self.model.nq}/{self.model.nv} differ from the env's "
                             f"{env.sim.qpos.shape[1]}/{env.sim.qvel.shape[1]}")

    def _load(self, i: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        self.data[i].qpos[:] = qpos
        self.data[i].qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data[i])

    def reset(self, worlds: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        for i in worlds:
            self._load(i, qpos[i], qvel[i])
            self.ctrl[i].reset(self.data[i])
            self.clock[i] = 0.0
            self.wrong_for[i] = 0

    def sync_clocks(self, contact: np.ndarray) -> int:
        """Move each expert's gait clock to the phase whose planned stance best matches its world's
        measured foot contacts ``contact`` (num_envs, 4) bool, where the plan has been wrong on two
        feet or more for ``sync_after`` steps in a row (nearest such phase first; the expert's own
        feet lag its plan by a step or two at every lift-off and touchdown, which must not move it).
        The idea: a learner that left the expert's phase is labelled with the expert's phase, which
        its state does not show, so the labels contradict each other (the fit error grew every round
        without it, ``dagger_probe_no_sync_s44.json``). It made things worse (the expert alone fell
        more, and the fit error started higher: ``dagger_probe_sync_s44_partial.json``), so it is off
        by default. Returns how many clocks moved."""
        moved = 0
        for i, c in enumerate(self.ctrl):
            gait = c.gait
            now = int((gait.contact(self.clock[i]) != contact[i]).sum())
            self.wrong_for[i] = self.wrong_for[i] + 1 if now >= 2 else 0
            if self.wrong_for[i] < self.sync_after:
                continue
            shifts = np.arange(1, self.sync_grid) / self.sync_grid
            shifts = shifts[np.argsort(np.minimum(shifts, 1 - shifts), kind="stable")]  # nearest first
            best, best_shift = now, 0.0
            for d in shifts:
                miss = int((gait.contact(self.clock[i] + d * gait.period) != contact[i]).sum())
                if miss < best:
                    best, best_shift = miss, d
            if best_shift:
                self.clock[i] += best_shift * gait.period
                self.wrong_for[i] = 0
                moved += 1
        return moved

    def torques(self, qpos: np.ndarray, qvel: np.ndarray, command: np.ndarray) -> np.ndarray:
        """(num_envs, J) each controller's torques at its world's state, N·m; advances the clocks."""
        tau = np.zeros((len(self.ctrl), self.num_joints))
        for i, c in enumerate(self.ctrl):
            self._load(i, qpos[i], qvel[i])
            tau[i], _ = c.compute(c.kin.read(self.data[i]), self.clock[i], command[i])
        self.clock += self.dt
        return tau


def rollout(env, experts: Experts, policy, beta: float, steps: int, clf, gait_index: int, kp, kd, default, scale,
            gen: torch.Generator, drop_before_fall: int, phase_sync: bool) -> tuple[torch.Tensor, torch.Tensor, dict]:
    """One round: (obs, expert action) of every world and step, less the ``drop_before_fall`` steps
    before each fall (a falling robot's expert labels teach nothing the policy can use), and what the
    executed motion scored."""
    obs = env.reset()
    n = env.num_envs
    experts.reset(np.arange(n), env.sim.qpos.cpu().double().numpy(), env.sim.qvel.cpu().double().numpy())
    xs, ys, contacts, falls = [], [], [], []
    fell = torch.zeros(n, dtype=torch.bool)
    err_sum, err_cnt, since = torch.zeros(n), torch.zeros(n), torch.zeros(n)
    synced = 0
    for _ in range(steps):
        qpos, qvel = env.sim.qpos.cpu().double().numpy(), env.sim.qvel.cpu().double().numpy()
        if phase_sync:
            synced += experts.sync_clocks(env.feet_contact.cpu().numpy())
        tau = torch.as_tensor(experts.torques(qpos, qvel, env.command.command.cpu().double().numpy()), dtype=torch.float32)
        expert = pd_action(env.joint_pos.cpu(), env.joint_vel.cpu(), tau, kp, kd, default, scale)
        with torch.inference_mode():
            learner = policy(obs).cpu()
        use_expert = torch.rand(n, 1, generator=gen) < beta
        xs.append(obs["policy"].cpu().clone())
        ys.append(expert)
        previous = env.command.command.cpu().clone()
        obs, _, done, _ = env.step(torch.where(use_expert, expert, learner).to(env.device))
        done = done.cpu()
        falls.append(done & env.terminations.terminated.cpu())
        fell |= falls[-1]
        contacts.append(env.feet_contact.cpu().float())
        changed = (env.command.command.cpu() != previous).any(-1) | done
        since = torch.where(changed, torch.zeros_like(since), since + env.dt)
        valid = (since >= 1.0) & ~fell
        err_sum += (env.command.command.cpu()[:, :2] - env.base_lin_vel_b.cpu()[:, :2]).norm(dim=-1) * valid
        err_cnt += valid
        if done.any():
            worlds = np.flatnonzero(done.numpy())
            experts.reset(worlds, env.sim.qpos.cpu().double().numpy(), env.sim.qvel.cpu().double().numpy())
    contacts = torch.stack(contacts, 1)  # (n, steps, 4)
    falls = torch.stack(falls, 0).float()  # (steps, n): the step that ended in a fall
    # keep[t, b]: no fall of world b within steps t .. t + drop_before_fall - 1
    ahead = torch.nn.functional.pad(falls.T[:, None], (0, drop_before_fall - 1))  # (n, 1, steps + d - 1)
    keep = torch.nn.functional.max_pool1d(ahead, drop_before_fall, stride=1)[:, 0].T < 0.5 if drop_before_fall > 0 \
        else torch.ones_like(falls, dtype=torch.bool)
    keep = keep.reshape(-1)
    label, share = clf.classify_rollout(contacts[:, int(round(2.0 / env.dt)):])
    score = {"beta": beta, "worlds": n, "steps": steps, "fell": float(fell.float().mean()),
             "recognized": float(((label == gait_index) & ~fell).float().mean()),
             "window_share": {c: float(share[:, i].mean()) for i, c in enumerate(clf.names)},
             "duty_factor": contacts.mean((0, 1)).tolist(),
             "vel_error_mps": float(err_sum.sum() / err_cnt.sum().clamp_min(1)),
             "samples_kept": float(keep.float().mean()), "clock_syncs_per_world_s": synced / (n * steps * env.dt)}
    return torch.cat(xs)[keep], torch.cat(ys)[keep], score


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--gait", default="pace")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--steps", type=int, default=250, help="policy steps per round (5 s)")
    p.add_argument("--anchor-source", choices=("own", "checkpoint"), default="own",
                   help="own: the learner's rollouts of every round; checkpoint: the checkpoint's rollouts only")
    p.add_argument("--drop-before-fall", type=int, default=25, help="steps before a fall left out of the data")
    p.add_argument("--expert-rounds", type=int, default=4, help="rounds with beta = 1, 1/2, 1/4, ... before the learner's own")
    p.add_argument("--phase-sync", type=int, choices=(0, 1), default=0,
                   help="1: move an expert's gait clock to its world's measured contacts (Experts.sync_clocks; "
                        "worse in session 44, dagger_probe_sync_s44_partial.json)")
    add_fit_arguments(p, 30, 3e-4)
    a = p.parse_args(argv)
    root = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(root))
    from legged_lab.runner import load_run_cfg, make_env
    from tools.latent.gait_classifier import GaitClassifier

    t0 = time.time()
    torch.manual_seed(a.seed)
    gen = torch.Generator().manual_seed(a.seed)
    base = ["task=latent-style-go1", "device=cpu", f"seed={a.seed}", "env.commands.start_from_data=0.0"]
    env = make_env(load_run_cfg([*base, f"env.num_envs={a.num_envs}", f"env.commands.forced_style={a.gait}"]))
    cfg = load_run_cfg([*base, f"env.num_envs={a.num_envs}", "env.commands.forced_style=split"])
    anchor_env = make_env(cfg)
    style = env.command.model
    clf = GaitClassifier.from_dict(style.classifier_dict)
    kp, kd, default, scale = pd_constants(env)
    experts = Experts(env, a.gait)

    runner, actor, original = load_actor(env, cfg, a.checkpoint)
    policy = runner.get_inference_policy("cpu")
    # The anchor: the checkpoint's own outputs, on the states the learner visits under the other gaits'
    # codes (its rollouts before each fit, aggregated as DAgger does): the checkpoint is the teacher there.
    anchor: list[torch.Tensor] = []
    other = torch.as_tensor([style.gait_names[int(g)] != a.gait for g in anchor_env.command.gait])


    def grow_anchor() -> dict:
        obs, fell = own_rollouts(anchor_env, policy, a.anchor_steps, other)
        anchor.append(obs)
        return {"other_gaits_fell": float(fell[other].float().mean())}

    grow_anchor()
    blob = torch.load(a.checkpoint, map_location="cpu", weights_only=False)
    gi = clf.names.index(a.gait)
    betas = [1.0 / 2**r if r < a.expert_rounds else 0.0 for r in range(a.rounds)]
    data_x, data_y, rounds = [], [], []
    for r, beta in enumerate(betas):
        tr = time.time()
        x, y, score = rollout(env, experts, policy, beta, a.steps, clf, gi, kp, kd, default, scale, gen,
                              a.drop_before_fall, bool(a.phase_sync))
        data_x.append(x)
        data_y.append(y)
        own = grow_anchor() if r > 0 and a.anchor_source == "own" else {}
        fit = fit_actor(actor, torch.cat(data_x), torch.cat(data_y), torch.cat(anchor), a.anchor_weight, a.epochs,
                        a.lr, reference=original)
        policy = runner.get_inference_policy("cpu")
        save_with_actor(blob, actor, Path(a.out).with_name(f"{Path(a.out).stem}_round{r}.pt"))
        rounds.append({"round": r, **score, **own, "fit": fit, "wall_s": time.time() - tr})
        print(json.dumps(rounds[-1]), file=sys.stderr)
    save = Path(a.out).with_suffix(".pt")
    save_with_actor(blob, actor, save)
    res = {"checkpoint": a.checkpoint, "gait": a.gait, "num_envs": a.num_envs, "steps": a.steps, "epochs": a.epochs,
           "lr": a.lr, "anchor_weight": a.anchor_weight, "anchor_samples": len(torch.cat(anchor)), "seed": a.seed,
           "betas": betas, "drop_before_fall": a.drop_before_fall, "anchor_source": a.anchor_source,
           "phase_sync": a.phase_sync,
           "rounds": rounds, "saved": str(save)}
    res["eval"] = evaluate(save, Path(a.out).with_name(Path(a.out).stem + "_eval.json"), a.eval_envs, a.eval_steps)
    res["wall_s"] = time.time() - t0
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(json.dumps({"rounds": [{k: v for k, v in r.items() if k != "fit"} for r in rounds], "eval": res["eval"]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
