"""Train a jump task (tasks/jumping) under a wall-clock deadline and measure its landing success.

    python experiments/jump_warmstart/train_jump.py --task jump-mini_cheetah --out OUT [--deadline UNIX_S]
        [--reserve 60] [--iterations 1000] [--num-envs 4096] [--device cuda] [key=value ...]

Writes FLAT into ``--out``: ``TAG_metrics.jsonl`` (per iteration: wall time, mean reward, episode
length, training success rate of the episodes that ended in that iteration), ``TAG_model.pt``,
``TAG_policy.onnx`` and ``TAG_summary.json`` with the evaluation: every world runs one episode
from reset with the deterministic policy and its verdict (``tasks.jumping.mdp.jump_end``: reached
the jump's end safely and stands in the landing zone) is counted, so the success rate is over
``num_envs`` episodes. The same count for a non-learned baseline, replaying the reference's joint
positions through the robot's PD, is reported beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import torch


def one_episode_each(env, act) -> dict:
    """Reset every world, step until each has ended one episode; verdict of that first episode.
    ``act(obs) -> actions``. Host reads happen between env steps only."""
    ref = env.command
    obs = env.reset()
    ref.read_success(clear=True)
    ref.ended.zero_()
    seen = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    first = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    jump = ref.jump.clone()
    with torch.inference_mode():
        for _ in range(ref.T + 2):
            obs, _, _, _ = env.step(act(obs))
            new = ref.ended & ~seen
            first |= new & ref.last_success
            seen |= new
            ref.ended.zero_()
    n = int(seen.sum())
    has_obstacle = ref.library_commands[jump, 2] > 0
    out = {"episodes": n, "successes": int(first.sum()), "success_rate": float(first.sum()) / max(n, 1)}
    for name, sel in (("obstacle", has_obstacle), ("flat", ~has_obstacle)):
        k = int((seen & sel).sum())
        out[f"success_rate_{name}"] = float((first & sel).sum()) / k if k else None
        out[f"episodes_{name}"] = k
    return out


def replay_reference(env):
    """Actions that command the reference's next joint positions (the PD-replay baseline)."""
    def act(obs):
        ref = env.command
        q = ref.qpos_ref[ref.rows(1)][:, env.joint_qpos_idx]
        return (q - env.default_joint_pos) / env.action_scale
    return act


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="jump-mini_cheetah")
    ap.add_argument("--tag", default=None)
    ap.add_argument("--out", required=True)
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--deadline", type=float, default=None, help="unix time by which everything must be written")
    ap.add_argument("--reserve", type=float, default=60.0, help="s kept after training for evaluation and saving")
    ap.add_argument("--num-envs", type=int, default=4096)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--log-root", default=os.path.join(tempfile.gettempdir(), "jump_runs"))
    ap.add_argument("overrides", nargs="*", help="extra key=value config overrides")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(argv)
    tag = a.tag or a.task

    from legged_lab.runner import load_run_cfg
    from legged_lab.train import TrainHooks, train

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log_dir = Path(a.log_root) / tag
    cfg = load_run_cfg([f"task={a.task}", f"env.num_envs={a.num_envs}", f"agent.max_iterations={a.iterations}",
                        f"device={a.device}", f"seed={a.seed}", "eval_steps=0", *a.overrides])
    t_build = time.time()
    metrics = open(out / f"{tag}_metrics.jsonl", "w")
    run: dict = {}  # what the hooks learn: the runner, the time limit, the build and start times

    def start(runner) -> None:
        limit = None if a.deadline is None else a.deadline - time.time() - a.reserve
        runner.time_limit_s = limit
        run.update(runner=runner, limit=limit, build_s=time.time() - t_build)
        env = runner.legged_env
        print(f"[{tag}] env and runner built in {run['build_s']:.1f} s; {env.command.library.num_jumps} jumps of up to "
              f"{env.command.T} frames; training time limit {limit} s", flush=True)
        run["t0"] = time.time()

    def record(it) -> None:
        runner = it.runner
        s = it.env.command.read_success(clear=True)  # one host read per iteration, outside the env step
        buf, lengths = runner.logger.rewbuffer, runner.logger.lenbuffer
        row = {"iteration": it.number, "wall_time_s": round(time.time() - run["t0"], 3),
               "train_success_rate": s["success_rate"], "train_episodes": s["episodes"],
               "mean_reward": round(sum(buf) / len(buf), 5) if len(buf) else None,
               "mean_episode_length": round(sum(lengths) / len(lengths), 2) if len(lengths) else None}
        metrics.write(json.dumps(row) + "\n")
        metrics.flush()

    def evaluate(runner) -> dict:
        t_eval = time.time()
        env = runner.legged_env
        policy = runner.get_inference_policy(str(env.device))
        ev = one_episode_each(env, policy)
        ev_replay = one_episode_each(env, replay_reference(env))
        return {"policy": ev, "reference_joint_replay": ev_replay, "eval_s": time.time() - t_eval}

    result = train(cfg, TrainHooks(on_start=start, on_iteration=record, evaluate=evaluate), log_dir=log_dir,
                   init_at_random_ep_len=False)
    metrics.close()
    runner, ev, wall = run["runner"], result["eval"], result["wall_time_s"]
    env = runner.legged_env
    final = log_dir / "model_final.pt"
    runner.save(str(final))
    shutil.copy(final, out / f"{tag}_model.pt")
    if (log_dir / "policy.onnx").exists():
        shutil.copy(log_dir / "policy.onnx", out / f"{tag}_policy.onnx")
    summary = {
        "task": a.task, "tag": tag, "num_envs": env.num_envs, "device": str(env.device),
        "gpu": torch.cuda.get_device_name(env.device) if env.device.type == "cuda" else "",
        "iterations": runner.current_learning_iteration + 1, "wall_time_s": round(wall, 2), "build_s": round(run["build_s"], 2),
        "stopped_by_time_limit": runner.stopped_at is not None, "time_limit_s": run["limit"],
        "env_steps_per_s": (runner.current_learning_iteration + 1) * cfg.agent.num_steps_per_env * env.num_envs / wall,
        "library": str(env.command.library.path.name), "library_jumps": env.command.library.num_jumps,
        "eval_policy": ev["policy"], "eval_reference_joint_replay": ev["reference_joint_replay"],
        "eval_s": round(ev["eval_s"], 2),
        "command_ranges": env.command.ranges(),
        "reward_weights": {k: t.weight for k, t in cfg.env.rewards.items()},
        "health": env.check_health(), "seed": a.seed,
    }
    (out / f"{tag}_summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps({k: summary[k] for k in ("tag", "iterations", "wall_time_s", "eval_policy",
                                               "eval_reference_joint_replay")}), flush=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
