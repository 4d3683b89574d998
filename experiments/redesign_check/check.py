"""Behaviour of one checkout, for comparing two (the layout redesign kept behaviour unchanged).

    python experiments/redesign_check/check.py out=FILE.json [tasks=all|none|NAME,NAME] [training=1] [bench=1]

Run from a checkout's root with that checkout's code first on ``sys.path``
(``cd CHECKOUT && PYTHONPATH=$PWD python path/to/check.py``); it writes, on CPU:

- ``steps``: per task, a digest of 20 seeded env steps (4 worlds, seeded random actions): the
  observations, rewards and dones, as bytes, so two checkouts agree bit for bit or not at all;
- ``training``: a seeded 3-iteration velocity-go1 training (16 worlds, 8 steps per iteration),
  a digest of its final weights, its per-iteration tracking error and its closing
  tracking evaluation;
- ``bench``: ``legged_lab.bench``'s CPU rates (64 worlds; noisy, compared as ratios).

``compare.py`` folds two such files into ``results.json``.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _tensors(tree) -> list[np.ndarray]:
    """Every tensor of a checkpoint's nested dicts, in key order (its optimizer state included)."""
    if isinstance(tree, torch.Tensor):
        return [tree.detach().numpy()]
    if isinstance(tree, dict):
        return [a for k in sorted(tree, key=str) for a in _tensors(tree[k])]
    if isinstance(tree, (list, tuple)):
        return [a for item in tree for a in _tensors(item)]
    return []


def step_digest(task: str, steps: int = 20, num_envs: int = 4) -> dict:
    from legged_lab.runner import load_run_cfg, make_env

    cfg = load_run_cfg([f"task={task}", "device=cpu", f"env.num_envs={num_envs}", "seed=3"])
    env = make_env(cfg)
    obs = env.reset()
    gen = torch.Generator().manual_seed(11)
    parts = []
    for _ in range(steps):
        actions = 0.3 * torch.randn(num_envs, env.num_actions, generator=gen)
        obs, rew, dones, _ = env.step(actions)
        policy_obs = obs["policy"] if isinstance(obs, dict) or hasattr(obs, "keys") else obs
        parts += [policy_obs.numpy(), rew.numpy(), dones.numpy()]
    return {"digest": _digest(*parts), "reward_sum": float(sum(p.sum() for p in parts[1::3]))}


def training_summary(log_root: str) -> dict:
    from legged_lab.runner import load_run_cfg
    from legged_lab.train import train

    cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=16", "agent.max_iterations=3",
                        "agent.num_steps_per_env=8", "seed=5", "eval_steps=120", f"log_root={log_root}"])
    summary = train(cfg)
    checkpoint = max(Path(summary["log_dir"]).glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    return {"weights_digest": _digest(*_tensors(torch.load(checkpoint, map_location="cpu", weights_only=False))),
            "lin_vel_error_history_mps": [h["lin_vel_error_mps"] for h in summary["history"]],
            "eval": summary.get("eval"), "iterations": summary["iterations"]}


def bench(out_dir: str) -> dict:
    cmd = [sys.executable, "-m", "legged_lab.bench", "task=velocity-go1", "device=cpu", "env.num_envs=64",
           "bench_steps=20", "repeats=3", "agent.num_steps_per_env=8", f"out={out_dir}"]
    subprocess.run(cmd, check=True, capture_output=True)
    result = json.loads(next(Path(out_dir).glob("bench_*.json")).read_text())
    return {k: result[k] for k in result if k.endswith("_per_s") or k.endswith("ratio")}


def main(argv: list[str]) -> None:
    args = dict(a.split("=", 1) for a in argv)
    from legged_lab import registry
    registry.names()  # loads the entry points
    chosen = args.get("tasks", "all")
    tasks = registry.names() if chosen == "all" else [] if chosen == "none" else chosen.split(",")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    result = {"commit": commit, "steps": {t: step_digest(t) for t in tasks}}
    with tempfile.TemporaryDirectory() as tmp:
        if args.get("training", "1") == "1":
            result["training"] = training_summary(tmp + "/logs")
        if args.get("bench", "1") == "1":
            result["bench"] = bench(tmp + "/bench")
    Path(args["out"]).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
