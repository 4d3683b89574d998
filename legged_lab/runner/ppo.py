"""The rsl-rl PPO runner of legged_lab: sync-free episode statistics, a bounded action std, the
env's own learners, per-iteration hooks and a stop condition, and an ONNX policy beside every
checkpoint."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from rsl_rl.runners import OnPolicyRunner

from legged_lab.agent import AgentCfg
from legged_lab.config import ConfigError
from legged_lab.envs.env import LeggedEnv
from legged_lab.envs.vecenv import RslRlVecEnv
from legged_lab.runner.distributed import distributed_rank
from legged_lab.runner.export import policy_metadata
from legged_lab.utils.torch_file import save_torch_file


def _sync_free_episode_stats(logger) -> None:
    """Make rsl-rl's logger keep its episode returns and lengths without a host sync per step.

    rsl-rl gathers the returns of the episodes that end at each step with ``nonzero`` and ``.cpu()``,
    which stalls the GPU pipeline once per env step. Here the ended episodes' returns and lengths
    are summed on the device, and once per iteration (at ``log``) their means replace the contents
    of ``rewbuffer``/``lenbuffer``: the logged "mean reward" is then the mean over the episodes that
    ended during the iteration (about as many as rsl-rl's last 100 at thousands of envs), and the
    previous value stays when none ended. Runs with intrinsic rewards keep rsl-rl's own path."""
    original_step, original_log = logger.process_env_step, logger.log
    ended = torch.zeros(3, device=logger.device)  # sum of returns, sum of lengths, count

    def process_env_step(rewards, dones, extras, intrinsic_rewards=None):
        if logger.writer is None:
            return
        if intrinsic_rewards is not None:
            original_step(rewards, dones, extras, intrinsic_rewards)
            return
        if "episode" in extras:
            logger.ep_extras.append(extras["episode"])
        elif "log" in extras:
            logger.ep_extras.append(extras["log"])
        logger.cur_reward_sum += rewards
        logger.cur_episode_length += 1
        done = dones.view(-1) > 0
        weight = done.float()
        ended[0] += (logger.cur_reward_sum * weight).sum()
        ended[1] += (logger.cur_episode_length * weight).sum()
        ended[2] += weight.sum()
        logger.cur_reward_sum.masked_fill_(done, 0.0)
        logger.cur_episode_length.masked_fill_(done, 0.0)

    def log(*args, **kwargs):
        returns, lengths, count = ended.tolist()  # one sync per iteration
        if count > 0:
            logger.rewbuffer.clear()
            logger.lenbuffer.clear()
            logger.rewbuffer.append(returns / count)
            logger.lenbuffer.append(lengths / count)
        ended.zero_()
        original_log(*args, **kwargs)

    logger.process_env_step, logger.log = process_env_step, log


def _project_noise_std(actor: torch.nn.Module) -> None:
    """Put a learned action std that an update pushed outside its ``std_range`` back on the bound.

    rsl-rl clamps the std only where it uses it, and a clamp passes no gradient beyond its bound:
    a std parameter that steps past ``agent.max_noise_std`` would stay there for good, its
    gradient zero, however much the loss asks for less noise. Projected onto the bound after every
    update it keeps its gradient (a clamp passes it at the bound itself), so the ceiling stays a
    ceiling and not a trap. Every rank projects the same all-reduced parameters alike."""
    for module in actor.modules():
        std_range = getattr(module, "std_range", None)
        if std_range is None:
            continue
        with torch.no_grad():
            if isinstance(getattr(module, "std_param", None), torch.nn.Parameter):
                module.std_param.clamp_(std_range[0], std_range[1])
            if isinstance(getattr(module, "log_std_param", None), torch.nn.Parameter):
                module.log_std_param.clamp_(*module.log_std_range)


NONFINITE_WARN_FRACTION = 0.01
"""Share of an iteration's world-steps reset for a non-finite state above which training warns."""
NONFINITE_PATIENCE = 3
"""Consecutive iterations above that share after which training stops: its result would be wrong."""


class StopTraining(Exception):
    """Raised from inside the training loop once the time limit has passed or the stop condition
    holds; ``args[0]`` is the last iteration that ran."""


@dataclass
class Iteration:
    """What the per-iteration hook and the stop condition see, once per PPO iteration.

    They are called after the update (action std projected, the env's learners updated) and before
    rsl-rl logs the iteration, so ``runner.logger.rewbuffer`` still holds the previous log's episodes."""

    number: int
    runner: Runner
    stats: dict[str, Any]
    """The arguments rsl-rl logs the iteration with: ``loss_dict``, ``action_std`` (num_actions,),
    ``learning_rate``, ``collect_time`` and ``learn_time`` (s), ..."""

    @property
    def env(self) -> LeggedEnv:
        return self.runner.legged_env


class Runner(OnPolicyRunner):
    """OnPolicyRunner that exports ``policy.onnx`` beside every checkpoint and records the
    tracking error of each iteration with its wall time.

    ``on_iteration(Iteration)`` runs once per iteration; training stops (``StopTraining``) after the
    first iteration past ``time_limit_s`` of wall time or for which ``should_stop(Iteration)`` is true."""

    def __init__(self, env: LeggedEnv, agent: AgentCfg, log_dir: str | None, device: str, task: str,
                 time_limit_s: float | None = None, distributed: bool = False,
                 on_iteration: Callable[[Iteration], None] | None = None,
                 should_stop: Callable[[Iteration], bool] | None = None):
        self._distributed = distributed
        self.legged_env = env
        self.task = task
        self.time_limit_s = time_limit_s
        self.on_iteration, self.should_stop = on_iteration, should_stop
        self.history: list[dict[str, float]] = []
        self.stopped_at: int | None = None
        """The iteration after which ``StopTraining`` ended ``learn``, None while it did not."""
        self.stop_reason = ""
        self._nonfinite_seen, self._nonfinite_streak = float(env.nonfinite_count.item()), 0
        self._t0 = time.time()
        super().__init__(RslRlVecEnv(env), agent.to_runner_dict(), log_dir=log_dir, device=device)
        _sync_free_episode_stats(self.logger)
        log = self.logger.log

        def log_and_record(*args, **kwargs):
            # Called right after the PPO update, before anything reads the new weights.
            _project_noise_std(self.alg.actor)
            # The env's own learners train on the rollout just collected; their losses log with PPO's.
            losses = kwargs.get("loss_dict")
            for name, learner in env.learners.items():
                stats = learner.update()
                if losses is not None:
                    losses.update({f"{name}/{k}": v for k, v in stats.items()})
            it = kwargs.get("it", args[0] if args else 0)
            self._check_nonfinite(it)
            iteration = Iteration(it, self, kwargs)
            if self.on_iteration is not None:
                self.on_iteration(iteration)
            log(*args, **kwargs)
            self.history.append({"iteration": it, "wall_time_s": time.time() - self._t0,
                                 "lin_vel_error_mps": float(env.tracking_error_window().item())})
            if self._stops(iteration):
                self.stopped_at = it
                raise StopTraining(it)

        self.logger.log = log_and_record

    def _check_nonfinite(self, it: int) -> None:
        """Warn when more than ``NONFINITE_WARN_FRACTION`` of the iteration's world-steps were reset
        for a non-finite state, and stop with a ``ConfigError`` after ``NONFINITE_PATIENCE`` such
        iterations in a row. The env counts on the device; this reads the count once per iteration."""
        count = float(self.legged_env.nonfinite_count.item())
        world_steps = self.legged_env.num_envs * self.cfg["num_steps_per_env"]
        fraction = (count - self._nonfinite_seen) / world_steps
        self._nonfinite_seen = count
        self._nonfinite_streak = self._nonfinite_streak + 1 if fraction > NONFINITE_WARN_FRACTION else 0
        if not self._any_rank(self._nonfinite_streak >= NONFINITE_PATIENCE):
            if self._nonfinite_streak:
                print(f"warning: iteration {it}: {fraction:.1%} of the world-steps were reset for a non-finite "
                      f"state (NaN/inf or a speed > 1e3); training stops after {NONFINITE_PATIENCE} such "
                      f"iterations in a row", file=sys.stderr)
            return
        raise ConfigError(f"training stopped at iteration {it}: for {NONFINITE_PATIENCE} iterations in a row more "
                          f"than {NONFINITE_WARN_FRACTION:.0%} of the world-steps ({fraction:.1%} in the last) "
                          f"were reset for a non-finite state (NaN/inf or a speed > 1e3); the simulation is unstable: "
                          f"check the env.scene.timestep, the robot's gains and the env.events ranges")

    def _stops(self, iteration: Iteration) -> bool:
        if self.time_limit_s is None and self.should_stop is None:
            return False  # and no all-reduce
        timed_out = self.time_limit_s is not None and time.time() - self._t0 > self.time_limit_s
        asked = not timed_out and self.should_stop is not None and bool(self.should_stop(iteration))
        if not self._any_rank(timed_out or asked):
            return False
        # Over torchrun ranks, a rank that stops for another rank's clock says so as that rank would.
        self.stop_reason = "stop condition met" if asked else f"time limit of {self.time_limit_s} s reached"
        return True

    def _any_rank(self, here: bool) -> bool:
        """Whether training stops now: on one rank its own verdict, over torchrun ranks any rank's.

        Each rank's clock runs differently (rank 0 also logs and saves), and a rank that stops alone
        leaves the others blocked in the next gradient all-reduce, so the ranks agree first (one
        small all-reduce per iteration, outside the step)."""
        if not (self._distributed and torch.distributed.is_initialized()):
            return here
        flag = torch.tensor([float(here)], device=self.device)
        torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
        return bool(flag.item() > 0)

    def _configure_multi_gpu(self) -> None:
        """Data-parallel over torchrun ranks: NCCL on GPUs, gloo on CPU (rsl-rl itself knows only NCCL)."""
        if not self._distributed:
            super()._configure_multi_gpu()
            return
        rank, world = distributed_rank()
        self.gpu_world_size, self.gpu_global_rank = world, rank
        self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
        self.is_distributed = True
        self.cfg["multi_gpu"] = {"global_rank": rank, "local_rank": self.gpu_local_rank, "world_size": world}
        if not torch.distributed.is_initialized():
            backend = "nccl" if str(self.device).startswith("cuda") else "gloo"
            torch.distributed.init_process_group(backend=backend, rank=rank, world_size=world)

    def save(self, path: str, infos: dict | None = None) -> None:
        # What the checkpoint was trained on, so that loading it into another task can say so.
        # The sizes too, so that a later check need not read them off rsl-rl's layer names.
        infos = {**(infos or {}), "task": self.task, "robot": self.legged_env.robot.name,
                 "policy_obs_dim": int(self.legged_env.observations.group_dim("policy")),
                 "num_actions": int(self.legged_env.num_actions)}
        if self.legged_env.learners:
            infos["env_learners"] = {k: v.state_dict() for k, v in self.legged_env.learners.items()}
        # rsl-rl's own save, with the file written whole or not at all: a run killed while saving
        # would leave a truncated model_N.pt, the one that resume=RUN picks.
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = infos
        save_torch_file(saved, path)
        self.logger.save_model(path, self.current_learning_iteration)
        from legged_lab.io.policy_export import export_policy_onnx

        policy = self.alg.get_policy().as_onnx(verbose=False)
        policy.to("cpu").eval()
        export_policy_onnx(policy, int(policy.input_size), os.path.join(os.path.dirname(path), "policy.onnx"),
                           policy_metadata(self.legged_env, self.task))

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None):
        # A checkpoint saved on a GPU loads onto the runner's own device unless told otherwise.
        infos = super().load(path, load_cfg, strict, map_location or self.device)
        saved = (infos or {}).get("env_learners", {})
        for name, learner in self.legged_env.learners.items():
            # A checkpoint from before the learner existed restarts it; play never trains it anyway.
            if name in saved:
                learner.load_state_dict(saved[name])
        return infos
