"""Train one MIMOC task and log what the time-to-threshold is read from.

    python experiments/mimoc/train.py --task mimoc-go1 --tag go1 --out OUT [--time-limit 400]
        [--iterations 500] [--num-envs 4096] [--device cuda] [--snapshot-every 10] [key=value ...]

Writes FLAT into ``--out`` (the GPU protocol): ``TAG_metrics.jsonl`` (one line per iteration:
wall time since training started, the planar-velocity RMS error of the training rollouts against
the command and against the reference, mean reward, episode length, action std),
``TAG_snapshots.pt`` (the actor's weights every ``--snapshot-every`` iterations, for a
deterministic re-evaluation on CPU), ``TAG_model.pt`` (final checkpoint), ``TAG_policy.onnx``
and ``TAG_summary.json`` (iterations, wall time, first iteration whose training RMS error is below
the threshold, a deterministic evaluation of the final policy in the training env).

The training metric comes from the stochastic rollouts PPO collects (action noise included), so
the iteration it first drops below 0.1 m/s is an upper bound on the deterministic policy's.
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

THRESHOLD_MPS = 0.1


def deterministic_eval(env, policy, steps: int) -> dict:
    """Deterministic rollout in the training env (RSI, its DR and pushes): RMS planar velocity
    error (m/s) against the command and the reference, failure terminations per world-minute."""
    env.command.read_metric()
    obs = env.reset()
    fails = torch.zeros((), device=env.device)
    with torch.inference_mode():
        for _ in range(steps):
            obs, _, done, _ = env.step(policy(obs))
            fails += (done & env.terminations.terminated).sum()
    m = env.command.read_metric()
    minutes = env.num_envs * steps * env.dt / 60.0
    return {"vel_rms_error_mps": float(m["vel_rms_error_mps"]), "ref_vel_rms_error_mps": float(m["ref_vel_rms_error_mps"]),
            "falls_per_env_minute": float(fails) / minutes, "steps": steps, "envs": env.num_envs}


def actor_snapshot(runner) -> dict:
    """The actor's weights (observation normalizer included) in float16: half the size, and
    outputs within about 1e-3 of the float32 actor (the final snapshot is float32)."""
    return {k: (v.detach().half() if v.is_floating_point() else v.detach()).cpu().clone()
            for k, v in runner.alg.get_policy().state_dict().items()}


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", required=True)
    ap.add_argument("--tag", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--iterations", type=int, default=500)
    ap.add_argument("--time-limit", type=float, default=None, help="s of training wall time")
    ap.add_argument("--deadline", type=float, default=None,
                    help="unix time by which training must stop (after the env is built, the time limit becomes "
                         "deadline - now - --reserve, whichever of the two limits is shorter)")
    ap.add_argument("--reserve", type=float, default=40.0, help="s kept after training for eval and saving")
    ap.add_argument("--num-envs", type=int, default=4096)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--snapshot-every", type=int, default=10)
    ap.add_argument("--eval-steps", type=int, default=300)
    ap.add_argument("--log-root", default=os.path.join(tempfile.gettempdir(), "mimoc_runs"))
    ap.add_argument("--init-actor", default=None, help="actor weights to start from (bc_warmstart.py output)")
    ap.add_argument("overrides", nargs="*", help="extra key=value config overrides")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(argv)

    from legged_lab.runner import load_run_cfg
    from legged_lab.train import TrainHooks, train

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    # rsl-rl's own log folder (TensorBoard, periodic checkpoints) stays outside OUT; results are copied out flat.
    log_dir = Path(a.log_root) / a.tag
    cfg = load_run_cfg([f"task={a.task}", f"env.num_envs={a.num_envs}", f"agent.max_iterations={a.iterations}",
                        f"device={a.device}", f"seed={a.seed}", "eval_steps=0", *a.overrides])
    t_build = time.time()
    metrics = open(out / f"{a.tag}_metrics.jsonl", "w")
    snapshots: dict[int, dict] = {}
    first_below = {"iteration": None, "wall_time_s": None}
    run: dict = {}  # what the hooks learn: the runner, the time limit, the build and start times

    def start(runner) -> None:
        limit = a.time_limit
        if a.deadline is not None:
            left = a.deadline - time.time() - a.reserve
            limit = left if limit is None else min(limit, left)
        runner.time_limit_s = limit
        run.update(runner=runner, limit=limit, build_s=time.time() - t_build)
        if a.init_actor:
            init = torch.load(a.init_actor, map_location="cpu", weights_only=False)
            if init["task"].split("-")[:2] != a.task.split("-")[:2]:
                raise SystemExit(f"--init-actor: {a.init_actor} was fitted for {init['task']!r}, not {a.task!r}")
            missing = runner.alg.get_policy().load_state_dict(init["state"], strict=False)
            print(f"[{a.tag}] actor initialized from {a.init_actor} (kept: {missing.missing_keys})", flush=True)
        print(f"[{a.tag}] env and runner built in {run['build_s']:.1f} s; training time limit {limit} s", flush=True)
        run["t0"] = time.time()

    def record(it) -> None:
        runner, env = it.runner, it.env
        m = env.command.read_metric()  # one host read per iteration, outside the env step
        buf, lengths = runner.logger.rewbuffer, runner.logger.lenbuffer
        row = {"iteration": it.number, "wall_time_s": round(time.time() - run["t0"], 3),
               "vel_rms_error_mps": round(float(m["vel_rms_error_mps"]), 5),
               "ref_vel_rms_error_mps": round(float(m["ref_vel_rms_error_mps"]), 5),
               "mean_reward": round(sum(buf) / len(buf), 5) if len(buf) else None,
               "mean_episode_length": round(sum(lengths) / len(lengths), 2) if len(lengths) else None,
               "action_std": round(float(it.stats["action_std"].mean()), 4) if "action_std" in it.stats else None}
        metrics.write(json.dumps(row) + "\n")
        metrics.flush()
        if first_below["iteration"] is None and row["vel_rms_error_mps"] < THRESHOLD_MPS:
            first_below.update(iteration=it.number, wall_time_s=row["wall_time_s"])
        if it.number % a.snapshot_every == 0:
            snapshots[it.number] = {"wall_time_s": row["wall_time_s"], "state": actor_snapshot(runner)}

    def evaluate(runner) -> dict:
        t_eval = time.time()
        env = runner.legged_env
        ev = deterministic_eval(env, runner.get_inference_policy(str(env.device)), a.eval_steps) if a.eval_steps > 0 else None
        return {"deterministic": ev, "eval_s": time.time() - t_eval}

    result = train(cfg, TrainHooks(on_start=start, on_iteration=record, evaluate=evaluate), log_dir=log_dir)
    metrics.close()
    runner, ev, wall = run["runner"], result["eval"], result["wall_time_s"]
    env = runner.legged_env
    final = log_dir / "model_final.pt"
    runner.save(str(final))
    snapshots[runner.current_learning_iteration] = {
        "wall_time_s": wall, "state": {k: v.detach().cpu().clone() for k, v in runner.alg.get_policy().state_dict().items()}}
    torch.save({"task": a.task, "snapshots": snapshots}, out / f"{a.tag}_snapshots.pt")
    shutil.copy(final, out / f"{a.tag}_model.pt")
    shutil.copy(log_dir / "policy.onnx", out / f"{a.tag}_policy.onnx")
    iterations = runner.current_learning_iteration + 1
    summary = {
        "task": a.task, "tag": a.tag, "num_envs": env.num_envs, "device": str(env.device),
        "gpu": torch.cuda.get_device_name(env.device) if env.device.type == "cuda" else "",
        "iterations": iterations, "wall_time_s": round(wall, 2), "build_s": round(run["build_s"], 2),
        "stopped_by_time_limit": runner.stopped_at is not None, "time_limit_s": run["limit"],
        "env_steps_per_s": iterations * cfg.agent.num_steps_per_env * env.num_envs / wall,
        "threshold_mps": THRESHOLD_MPS,
        "first_below_threshold_training_metric": first_below,
        "final_eval_deterministic": ev["deterministic"], "eval_s": round(ev["eval_s"], 2),
        "command_ranges": env.command.ranges(), "reward_sigma": {k: v.tolist() if torch.is_tensor(v) else v for k, v in env.command.sigma.items()},
        "reward_weights": {k: t.weight for k, t in cfg.env.rewards.items()},
        "health": env.check_health(), "seed": a.seed,
    }
    (out / f"{a.tag}_summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps({k: summary[k] for k in ("tag", "iterations", "wall_time_s", "first_below_threshold_training_metric",
                                               "final_eval_deterministic")}))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
