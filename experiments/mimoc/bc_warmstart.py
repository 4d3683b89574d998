"""Behaviour-cloning warm start of the MIMOC actor from the reference dataset itself (CPU, seconds).

    python experiments/mimoc/bc_warmstart.py --task mimoc-go1 --out OUT.pt [--epochs 60]

Not part of MIMOC proper (which trains from scratch): a CPU stand-in for the GPU budget that this
session did not get. The targets are exact: the policy's action enters as a PD target, so the
action that makes the actuator give the reference torque at the start of a control step is

    a = ((tau_ref + kd qd) / kp + q - q0) / action_scale

and the observations are the policy's own terms computed from the logged states (same names,
scales and order as the env's layout; no noise). The actor (the task's 256x256x256 ELU MLP, with
its observation normalizer set to the dataset's statistics) is fitted by MSE; ``train.py
--init-actor OUT.pt`` starts PPO from it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def observations(layout: list[dict], a: dict, q0: np.ndarray) -> np.ndarray:
    parts = []
    for term in layout:
        n = term["name"]
        if n == "joint_pos_rel":
            v = a["joint_pos"] - q0
        elif n == "joint_vel":
            v = a["joint_vel"]
        elif n == "base_height":
            v = a["base_pos"][:, 2:3]
        elif n == "base_lin_vel":
            v = a["base_lin_vel_b"]
        elif n == "base_ang_vel":
            v = a["base_ang_vel_b"]
        elif n == "velocity_command":
            v = a["command"]
        elif n == "gait_clock":
            ang = 2 * math.pi * a["phase"]
            v = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        else:
            raise ValueError(f"bc_warmstart: observation term {n!r} is not computed from the dataset")
        v = np.asarray(v, dtype=np.float64) * term["scale"]
        if "clip" in term:
            v = np.clip(v, -term["clip"], term["clip"])
        parts.append(v)
    return np.concatenate(parts, axis=1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    torch.manual_seed(a.seed)
    from legged_lab import registry
    from legged_lab.runner import RunCfg, Runner, make_env
    from tasks.mimoc.reference import resolve
    from tools.reference import dataset as ref_dataset

    spec = registry.get(a.task)
    cfg = RunCfg(task=a.task, device="cpu", env=spec.env_cfg(), agent=spec.agent_cfg())
    cfg.env.num_envs = 1
    env = make_env(cfg)
    runner = Runner(env, cfg.agent, None, "cpu", a.task)
    actor = runner.alg.get_policy()
    layout = env.observation_layout("policy")
    q0 = env.default_joint_pos.numpy().astype(np.float64)
    kp, kd = env.kp.numpy().astype(np.float64), env.kd.numpy().astype(np.float64)
    ka = float(env.action_scale)
    obs, act = [], []
    for path in cfg.env.commands.datasets:
        arr, _ = ref_dataset.load(resolve(path))
        arr = {k: np.asarray(v, dtype=np.float64) for k, v in arr.items()}
        obs.append(observations(layout, arr, q0))
        act.append(((arr["joint_torque"] + kd * arr["joint_vel"]) / kp + arr["joint_pos"] - q0) / ka)
    x = torch.as_tensor(np.concatenate(obs), dtype=torch.float32)
    y = torch.as_tensor(np.concatenate(act), dtype=torch.float32)
    norm = actor.obs_normalizer
    mean, var = x.mean(0, keepdim=True), x.var(0, keepdim=True)
    norm._mean.copy_(mean)
    norm._var.copy_(var)
    norm._std.copy_(var.sqrt())
    norm.count.fill_(float(len(x)))
    xn = (x - mean) / (var.sqrt() + 1e-2)
    perm = torch.randperm(len(x))
    n_val = len(x) // 10
    val, tr = perm[:n_val], perm[n_val:]
    opt = torch.optim.Adam(actor.mlp.parameters(), lr=1e-3)
    for epoch in range(a.epochs):
        for idx in tr[torch.randperm(len(tr))].split(256):
            loss = (actor.mlp(xn[idx]) - y[idx]).square().mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        if epoch % 10 == 0 or epoch == a.epochs - 1:
            with torch.no_grad():
                v = (actor.mlp(xn[val]) - y[val]).square().mean().item()
            print(f"epoch {epoch}: train {loss.item():.4f}, val {v:.4f} (action variance {y.var().item():.3f})", flush=True)
    # The normalizer of rsl-rl divides by (std + eps); check the fitted actor through it.
    with torch.no_grad():
        pred = actor.as_onnx(verbose=False).eval()(x[val])
        err = (pred - y[val]).square().mean().item()
    state = {k: v.detach().clone() for k, v in actor.state_dict().items() if not k.startswith("distribution")}
    torch.save({"task": a.task, "state": state, "val_mse": err, "samples": len(x)}, a.out)
    print(json.dumps({"task": a.task, "samples": len(x), "val_mse_through_normalizer": err, "out": a.out}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
