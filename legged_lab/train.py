"""python -m legged_lab.train task=NAME [key=value ...]

Trains a registered task with rsl-rl PPO. Any config field can be overridden, e.g.
``env.num_envs=64 agent.max_iterations=2 device=cpu seed=1 robot.calibration=out/calibrated.yaml``.
Writes TensorBoard logs, checkpoints, ``policy.onnx`` and ``summary.json`` under
``logs/TASK/DATE_RUN/``; ``resume=PATH`` continues from a checkpoint (or a run folder's last readable one).
A script that needs more than this (its own metrics, a stop condition, another evaluation) calls
``train(cfg, TrainHooks(...))`` rather than rebuilding the loop.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from legged_lab.config import ConfigError
from legged_lab.runner.checkpoint import check_checkpoint_fits, load_checkpoint
from legged_lab.runner.distributed import close_distributed, distributed_rank
from legged_lab.runner.evaluation import EVAL_SETTLE_S, evaluate_tracking
from legged_lab.runner.ppo import Iteration, Runner, StopTraining
from legged_lab.runner.run_setup import (
    RunCfg,
    help_text,
    load_run_cfg,
    make_env,
    run_dir,
    save_config,
    write_json,
)
from legged_lab.utils.cli_args import check_creatable

# What torchrun (or another env:// launcher) sets for every rank; without them the rendezvous fails deep inside.
_LAUNCHER_VARS = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")


@dataclass
class TrainHooks:
    """What a script adds to :func:`train` instead of rebuilding its loop. All are optional."""

    on_start: Callable[[Runner], None] | None = None
    """Called once the runner is built (and resumed), right before the first iteration."""
    on_iteration: Callable[[Iteration], None] | None = None
    """Called once per iteration, after the PPO update (see :class:`Iteration`)."""
    should_stop: Callable[[Iteration], bool] | None = None
    """Checked once per iteration after it is logged; True ends training there, like ``time_limit_s``."""
    evaluate: Callable[[Runner], Any] | None = None
    """Replaces the tracking evaluation after training; what it returns is ``summary["eval"]``."""


def train(cfg: RunCfg, hooks: TrainHooks | None = None, *, log_dir: Path | None = None,
          init_at_random_ep_len: bool = True) -> dict:
    """Train ``cfg`` and return its summary (also written to ``LOG_DIR/summary.json``).

    ``log_dir``: the run folder (default ``log_root/TASK/DATE_RUN``). ``init_at_random_ep_len``:
    start the worlds at random points of their episodes, so that they do not all time out together."""
    hooks = hooks or TrainHooks()
    if cfg.distributed and (missing := [v for v in _LAUNCHER_VARS if v not in os.environ]):
        raise ConfigError(f"distributed=true: expected a torchrun launch (torchrun --nproc_per_node=N -m "
                          f"legged_lab.train ...), but the launcher's variables {', '.join(missing)} are not set; "
                          f"drop distributed=true to train in one process")
    # The log folder is made after the env is built; a log_root under a file would fail only then.
    check_creatable(cfg.log_root, "log_root", folder=True, error=ConfigError)
    rank, world = distributed_rank() if cfg.distributed else (0, 1)
    env = make_env(cfg)
    if hooks.evaluate is None and 0 < cfg.eval_steps * env.dt <= EVAL_SETTLE_S:
        raise ConfigError(f"eval_steps={cfg.eval_steps}: the evaluation counts a step only {EVAL_SETTLE_S:g} s after a "
                          f"command change, so at {env.dt:g} s per policy step it needs more than "
                          f"{int(EVAL_SETTLE_S / env.dt)} steps (eval_steps=0 skips it)")
    if cfg.resume:  # before the log folder and the runner's model summary
        check_checkpoint_fits(cfg.resume, env, cfg.task, "resume")
    # Made once every check has passed, so that a refused run leaves no folder; only rank 0 writes in it.
    log_dir = run_dir(cfg, create=rank == 0) if log_dir is None else Path(log_dir)
    if rank == 0:
        save_config(cfg, log_dir)
    # Only rank 0 logs, saves checkpoints and exports.
    runner = Runner(env, cfg.agent, str(log_dir) if rank == 0 else None, str(env.device), cfg.task,
                    cfg.time_limit_s, distributed=cfg.distributed, on_iteration=hooks.on_iteration,
                    should_stop=hooks.should_stop)
    if cfg.resume:
        load_checkpoint(runner, cfg.resume, str(env.device), "resume")
        print(f"resumed from {cfg.resume} at iteration {runner.current_learning_iteration}")
    start_it = runner.current_learning_iteration
    if hooks.on_start is not None:
        hooks.on_start(runner)
    t0 = time.time()
    try:
        # A resumed run starts fresh worlds too (by default): without random episode lengths all of
        # them would time out together, every episode length, until falls spread them out again.
        runner.learn(cfg.agent.max_iterations, init_at_random_ep_len=init_at_random_ep_len)
    except StopTraining as stop:
        runner.current_learning_iteration = stop.args[0]
        if rank == 0:
            runner.save(str(log_dir / f"model_{stop.args[0]}.pt"))
            print(f"{runner.stop_reason} at iteration {stop.args[0]}")
    wall = time.time() - t0
    iterations = runner.current_learning_iteration - start_it + 1
    steps = iterations * cfg.agent.num_steps_per_env * env.num_envs * world
    summary = {
        "task": cfg.task, "num_envs": env.num_envs, "world_size": world, "device": str(env.device), "seed": cfg.seed,
        "gpu": torch.cuda.get_device_name(env.device) if env.device.type == "cuda" else "",
        # A resumed run counts its own iterations; start_iteration is the checkpoint's.
        "iterations": iterations, "start_iteration": start_it, "resumed_from": cfg.resume or "",
        "wall_time_s": wall, "env_steps_per_s": steps / wall,
        "history": runner.history, "health": env.check_health(), "log_dir": str(log_dir),
    }
    if rank != 0:
        return summary
    if hooks.evaluate is not None:
        summary["eval"] = hooks.evaluate(runner)
    elif cfg.eval_steps > 0:
        summary["eval"] = evaluate_tracking(env, runner.get_inference_policy(str(env.device)), cfg.eval_steps)
    write_json(log_dir / "summary.json", summary)
    print(f"trained {iterations} iterations in {wall:.1f} s ({summary['env_steps_per_s']:.0f} env-steps/s); "
          f"logs in {log_dir}")
    _print_evaluation(summary.get("eval"))
    return summary


def _print_evaluation(evaluation: Any) -> None:
    if not (isinstance(evaluation, dict) and "lin_vel_error_mps" in evaluation):
        return
    if evaluation["lin_vel_error_mps"] is None:
        print(f"warning: evaluation: no step was counted in {evaluation['eval_steps']} policy steps (a step counts "
              f"{EVAL_SETTLE_S:g} s after its world's last command change or reset); falls per env-minute: "
              f"{evaluation['falls_per_env_minute']:.1f}", file=sys.stderr)
        return
    print(f"evaluation: lin-vel error {evaluation['lin_vel_error_mps']:.3f} m/s, "
          f"yaw-rate error {evaluation['ang_vel_error_radps']:.3f} rad/s")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        if (text := help_text(argv, __doc__, "legged_lab.train")) is not None:
            print(text)
            return 0
        cfg = load_run_cfg(argv)
        train(cfg)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    close_distributed()
    return 0


if __name__ == "__main__":
    sys.exit(main())
