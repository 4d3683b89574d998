"""Everything train and play share: the run config, building the env and the rsl-rl runner,
checkpoint + ONNX export, and the velocity-tracking evaluation."""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import yaml
from rsl_rl.runners import OnPolicyRunner

from legged_lab import registry
from legged_lab.agent import AgentCfg, agent_error
from legged_lab.config import ConfigError, apply_overrides, parse_overrides, to_dict
from legged_lab.envs.cfg import EnvCfg, config_error
from legged_lab.envs.env import LeggedEnv
from legged_lab.envs.vecenv import RslRlVecEnv
from legged_lab.sim.simulation import resolve_device
from legged_lab.utils.torch_file import READ_ERRORS, first_line, load_torch_file

# Per-policy-step command change (m/s, rad/s) above which evaluate_tracking counts a new command.
_COMMAND_JUMP = 0.05
# Seconds after a command change before evaluate_tracking counts a step's error.
EVAL_SETTLE_S = 1.0

ALIASES = {"robot": "env.robot"}


@dataclass
class RunCfg:
    task: str = ""
    device: str = "auto"
    """"auto" (CUDA when there is one), "cpu", "cuda" or "cuda:N"."""
    seed: int = 42
    resume: str | None = None
    """Checkpoint (.pt) to continue training from."""
    log_root: str = "logs"
    run_name: str = ""
    distributed: bool = False
    """Data-parallel over torchrun ranks (one GPU each)."""
    time_limit_s: float | None = None
    """Stop training after this much wall time (checked once per iteration), s."""
    eval_steps: int = 250
    """Policy steps of the deterministic tracking evaluation after training (0 turns it off)."""
    # play only
    checkpoint: str | None = None
    policy: str = "checkpoint"
    """"checkpoint", "zero" or "random"."""
    steps: int = 500
    video: str | None = None
    record: str | None = None
    record_encoding: str = "json"
    env: EnvCfg = field(default_factory=EnvCfg)
    agent: AgentCfg = field(default_factory=AgentCfg)


def load_run_cfg(argv: list[str]) -> RunCfg:
    """Parse ``task=NAME key=value ...`` into a RunCfg built from the task's registered configs."""
    overrides = parse_overrides(argv)
    tasks = [v for k, v in overrides if k == "task"]
    if not tasks:
        raise ConfigError(f"task: missing; give task=NAME, one of: {', '.join(registry.names())}")
    try:
        spec = registry.get(str(tasks[-1]))
    except KeyError as e:
        raise ConfigError(str(e.args[0])) from None
    cfg = RunCfg(task=spec.name, env=spec.env_cfg(), agent=spec.agent_cfg())
    apply_overrides(cfg, [(k, v) for k, v in overrides if k != "task"], ALIASES)
    positive = {"env.num_envs": cfg.env.num_envs, "steps": cfg.steps, "agent.max_iterations": cfg.agent.max_iterations,
                "agent.num_steps_per_env": cfg.agent.num_steps_per_env, "agent.save_interval": cfg.agent.save_interval}
    for key, value in positive.items():
        if value < 1:
            raise ConfigError(f"{key}: expected a positive integer, got {value}")
    if cfg.eval_steps < 0:
        raise ConfigError(f"eval_steps: expected 0 (no evaluation) or a positive integer, got {cfg.eval_steps}")
    if cfg.time_limit_s is not None and not cfg.time_limit_s > 0:
        raise ConfigError(f"time_limit_s: expected a positive number of seconds or null (no limit), "
                          f"got {cfg.time_limit_s}")
    try:
        resolve_device(cfg.device)
    except ValueError as e:  # raised from the simulation otherwise, as a traceback
        raise ConfigError(str(e)) from None
    if (error := config_error(cfg.env) or agent_error(cfg.agent)) is not None:
        raise ConfigError(error)
    if cfg.policy not in ("checkpoint", "zero", "random"):
        raise ConfigError(f"policy: expected checkpoint, zero or random, got {cfg.policy!r}")
    if cfg.resume:
        cfg.resume = latest_checkpoint(cfg.resume, "resume")
        check_checkpoint_file(cfg.resume, "resume")
    if cfg.policy == "checkpoint" and cfg.checkpoint:
        cfg.checkpoint = latest_checkpoint(cfg.checkpoint, "checkpoint")
        check_checkpoint_file(cfg.checkpoint, "checkpoint")
    if cfg.env.robot.calibration:
        if not Path(cfg.env.robot.calibration).is_file():
            raise ConfigError(f"robot.calibration: file {cfg.env.robot.calibration!r} not found")
        from legged_lab.calibration import CalibrationError, load_calibration

        try:  # read again when the model is built; here so that a bad file stops before the env exists
            load_calibration(cfg.env.robot.calibration, cfg.env.robot)
        except CalibrationError as e:
            raise ConfigError(f"robot.calibration: {e}") from None
    return cfg


HELP_FLAGS = ("-h", "--help", "help")


def help_text(argv: list[str], doc: str, program: str) -> str | None:
    """What ``-h``/``--help`` prints for ``python -m PROGRAM``, or None when ``argv`` asks for none.

    Without ``task=`` it is the usage and the task list; with one it is that task's whole config,
    overrides applied, as YAML: every key a ``key=value`` can reach, with its default.
    """
    if not any(a in HELP_FLAGS for a in argv):
        return None
    rest = [a for a in argv if a not in HELP_FLAGS]
    text = doc.strip() + "\n"
    if not any(a.startswith("task=") for a in rest):
        tasks = "\n".join(f"  {name:28s} {registry.get(name).description}" for name in registry.names())
        return f"{text}\ntasks:\n{tasks}\n\npython -m {program} task=NAME --help prints that task's settings."
    cfg = load_run_cfg(rest)
    return f"{text}\nsettings of task {cfg.task} (key=value overrides any of them):\n" + yaml.safe_dump(
        to_dict(cfg), sort_keys=False)


def make_env(cfg: RunCfg) -> LeggedEnv:
    device, seed = cfg.device, cfg.seed
    if cfg.distributed:
        # One GPU per rank, Warp pinned to it too; different rollouts per rank.
        rank, _ = distributed_rank()
        local = int(os.getenv("LOCAL_RANK", "0"))
        if device in ("auto", "cuda") and torch.cuda.is_available():
            device = f"cuda:{local}"
            torch.cuda.set_device(local)
        seed = cfg.seed + rank
    return LeggedEnv(cfg.env, device=device, seed=seed)


def policy_metadata(env: LeggedEnv, task: str) -> dict[str, Any]:
    """The metadata policy.md requires in every exported ONNX policy."""
    return {
        "robot": env.robot.name,
        "task": task,
        "joint_names": env.joint_names,
        "default_joint_pos": env.default_joint_pos.tolist(),
        "kp": env.kp.tolist(),
        "kd": env.kd.tolist(),
        "torque_limit": env.torque_limit.tolist(),
        "action_scale": env.action_scale,
        "action": {"type": "joint_pos_residual"},
        "control_dt": repr(env.dt),
        "physics_dt": repr(env.physics_dt),
        "observation": env.observation_layout("policy"),
        "commands": [env.command.ranges()],
    }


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


class TimeLimitReached(Exception):
    """Raised from inside the training loop when ``time_limit_s`` has passed."""


class Runner(OnPolicyRunner):
    """OnPolicyRunner that exports ``policy.onnx`` beside every checkpoint and records the
    tracking error of each iteration with its wall time."""

    def __init__(self, env: LeggedEnv, agent: AgentCfg, log_dir: str | None, device: str, task: str,
                 time_limit_s: float | None = None, distributed: bool = False):
        self._distributed = distributed
        self.legged_env = env
        self.task = task
        self.history: list[dict[str, float]] = []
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
            log(*args, **kwargs)
            it = kwargs.get("it", args[0] if args else 0)
            self.history.append({"iteration": it, "wall_time_s": time.time() - self._t0,
                                 "lin_vel_error_mps": float(env.tracking_error_window().item())})
            if time_limit_s is not None and self._time_is_up(time.time() - self._t0 > time_limit_s):
                raise TimeLimitReached(it)

        self.logger.log = log_and_record

    def _time_is_up(self, here: bool) -> bool:
        """Whether training stops now: on one rank its own clock, over torchrun ranks any rank's.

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
        super().save(path, infos)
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


def distributed_rank() -> tuple[int, int]:
    """(global rank, world size) from torchrun's environment; (0, 1) outside torchrun."""
    return int(os.getenv("RANK", "0")), int(os.getenv("WORLD_SIZE", "1"))


def close_distributed() -> None:
    """Leave the torchrun process group, if one is open, once every rank has reached this point.

    Without the barrier a rank that finishes first tears its connections down while a peer still
    talks to it, and gloo can abort the peer at exit (SIGABRT) although training succeeded."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        if torch.distributed.get_backend() == "nccl":
            # NCCL otherwise guesses the barrier's GPU; make_env pinned this rank to its own.
            torch.distributed.barrier(device_ids=[torch.cuda.current_device()])
        else:
            torch.distributed.barrier()
        torch.distributed.destroy_process_group()


def latest_checkpoint(path: str, key: str) -> str:
    """``path`` itself, or for a run folder (``logs/TASK/DATE_RUN``) its ``model_N.pt`` with the
    largest N, as legged_gym's ``load_run`` picks the last checkpoint of a run."""
    folder = Path(path)
    if not folder.is_dir():
        return path
    numbered = []
    for candidate in folder.glob("model_*.pt"):
        suffix = candidate.stem.removeprefix("model_")
        if suffix.isdigit():
            numbered.append((int(suffix), candidate))
    if not numbered:
        raise ConfigError(f"{key}: the folder {path!r} holds no model_N.pt (expected a run folder of "
                          f"legged_lab.train, or a checkpoint file)")
    return str(max(numbered)[1])


def check_checkpoint_file(path: str, key: str) -> None:
    """Refuses a missing file or one that is not a saved training state, before any env or runner is built.

    Read here rather than first at ``runner.load`` so that a wrong path stops the run before the
    runner prints its model summary and before train writes a log folder. Whether the networks'
    sizes fit the task is checked by :func:`check_checkpoint_fits` and :func:`load_checkpoint`.
    """
    if not Path(path).is_file():
        raise ConfigError(f"{key}: checkpoint file {path!r} not found")
    stat = os.stat(path)
    _checkpoint_facts(path, key, stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=8)
def _checkpoint_facts(path: str, key: str, mtime_ns: int, size: int) -> tuple[tuple[int, int] | None, str | None]:
    """(actor input and output widths, or None where neither the saved infos nor an rsl-rl MLP
    give them; the task it was trained on, or None) of a training checkpoint, or the ``ConfigError``
    for one that is not. Keyed on the file's time and size, so that the config check and
    :func:`check_checkpoint_fits` read it once."""
    state = load_torch_file(path, "a training checkpoint (a model_N.pt written by legged_lab.train)", key, ConfigError)
    if not isinstance(state, dict) or "iter" not in state:
        found = sorted(state)[:6] if isinstance(state, dict) else type(state).__name__
        raise ConfigError(f"{key}: {path!r} is not a training checkpoint (expected a dict with the models' "
                          f"state dicts and 'iter', as legged_lab.train writes; found {found})")
    infos = state.get("infos") if isinstance(state.get("infos"), dict) else {}
    if isinstance(infos.get("policy_obs_dim"), int) and isinstance(infos.get("num_actions"), int):
        return (infos["policy_obs_dim"], infos["num_actions"]), infos.get("task")
    # Checkpoints from before the sizes were saved: the first and last linear layer of rsl-rl's actor MLP.
    actor = state.get("actor_state_dict", {})
    layers = [v for k, v in actor.items() if k.startswith("mlp.") and k.endswith(".weight") and v.dim() == 2]
    widths = (int(layers[0].shape[1]), int(layers[-1].shape[0])) if layers else None
    return widths, infos.get("task")


def check_checkpoint_fits(path: str, env: LeggedEnv, task: str, key: str) -> None:
    """Compares the actor's input and output widths saved in ``path`` with ``env``'s observation and
    action sizes before a runner is built, so that a checkpoint of another task is refused in one
    line (rsl-rl would print its model summary first). Checkpoints whose widths it cannot find
    pass on to :func:`load_checkpoint`, which checks every tensor."""
    stat = os.stat(path)
    saved, trained_on = _checkpoint_facts(path, key, stat.st_mtime_ns, stat.st_size)
    wanted = (env.observations.group_dim("policy"), env.num_actions)
    if saved is not None and saved != wanted:
        origin = f" on task {trained_on!r}" if trained_on else ""
        raise ConfigError(f"{key}: {path!r} was trained{origin} with {saved[0]} observations and {saved[1]} "
                          f"actions; task {task!r} has {wanted[0]} and {wanted[1]}")


def load_checkpoint(runner: Runner, path: str, device: str, key: str, actor_only: bool = False) -> None:
    """``runner.load`` with a clear error when the file is not a checkpoint of this task.

    ``actor_only``: load the policy alone (play and evaluation). The critic's privileged observations
    may change after a policy was trained; that must not stop the policy from running."""
    # A missing or foreign file is named as such here too: library callers (evaluation scripts) reach
    # this without the CLI's earlier check, and torch's load error would read as a size mismatch.
    check_checkpoint_file(path, key)
    try:
        infos = runner.load(path, load_cfg={"actor": True} if actor_only else None, map_location=device)
    except READ_ERRORS as e:  # torch's own messages are deep
        raise ConfigError(f"{key}: {path!r} is not a checkpoint of task {runner.task!r} with these "
                          f"observation/action sizes ({runner.legged_env.observations.group_dim('policy')} obs, "
                          f"{runner.legged_env.num_actions} actions): {first_line(e)}") from None
    trained_on = (infos or {}).get("task") if isinstance(infos, dict) else None
    if trained_on is not None and trained_on != runner.task:
        # The sizes fit, so this may be meant (a sim-to-sim check, a warm start); say it rather than refuse.
        print(f"warning: {key}: {path} was trained on task {trained_on!r}; running it in task {runner.task!r}",
              file=sys.stderr)


def load_policy(env: LeggedEnv, cfg: RunCfg, path: str, key: str = "checkpoint"):
    """The trained policy in ``path`` (actor only) as a function of the observations, for play and
    evaluation. Building the runner draws the initial weights of both networks from torch's random
    stream, so the stream is reseeded with ``cfg.seed`` afterwards: a rollout's random draws (resets,
    commands, observation noise) then depend on the seed alone, not on the networks' sizes (adding one
    critic input changed every latent evaluation's rollouts before this)."""
    runner = Runner(env, cfg.agent, None, str(env.device), cfg.task)
    load_checkpoint(runner, path, str(env.device), key, actor_only=True)
    policy = runner.get_inference_policy(str(env.device))
    torch.manual_seed(cfg.seed)
    return policy


def run_dir(cfg: RunCfg) -> Path:
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    name = stamp + (f"_{cfg.run_name}" if cfg.run_name else "")
    return Path(cfg.log_root) / cfg.task / name


def save_config(cfg: RunCfg, directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "config.yaml", "w") as f:
        yaml.safe_dump(to_dict(cfg), f, sort_keys=False)


@torch.inference_mode()
def evaluate_tracking(env: LeggedEnv, policy, steps: int, settle_s: float = EVAL_SETTLE_S) -> dict[str, float]:
    """Deterministic rollout over resampled commands; tracking errors after each command settles.

    Observation noise, pushes and randomized resets stay as configured; the error counts only
    steps at least ``settle_s`` after a command jump (a change of more than 0.05 m/s or rad/s
    in one policy step) and excludes worlds that fell. Raises ``ValueError`` when no step could be
    counted (a rollout shorter than the settling time), rather than report an error of 0.
    """
    obs = env.reset()
    lin_sum = torch.zeros((), device=env.device)
    ang_sum = torch.zeros((), device=env.device)
    count = torch.zeros((), device=env.device)
    falls = torch.zeros((), device=env.device)
    since_resample = torch.zeros(env.num_envs, device=env.device)
    for _ in range(steps):
        previous = env.command.command.clone()
        obs, _, done, _ = env.step(policy(obs))
        # A jump of the command restarts the settling time; a ramp (a reference's command moving
        # a little each step) does not, or a smoothly varying command would never count.
        changed = ((env.command.command - previous).abs() > _COMMAND_JUMP).any(-1) | done
        since_resample = torch.where(changed, torch.zeros_like(since_resample), since_resample + env.dt)
        valid = (since_resample >= settle_s) & ~done
        lin = (env.command.command[:, :2] - env.base_lin_vel_b[:, :2]).norm(dim=-1)
        ang = (env.command.command[:, 2] - env.base_ang_vel_b[:, 2]).abs()
        lin_sum += (lin * valid).sum()
        ang_sum += (ang * valid).sum()
        count += valid.sum()
        falls += (done & env.terminations.terminated).sum()
    n = float(count.item())
    if n == 0:
        raise ValueError(f"evaluate_tracking: no step was counted in {steps} policy steps of {env.dt:g} s: a step counts "
                         f"{settle_s:g} s after its world's last command change or reset; evaluate for longer")
    return {"lin_vel_error_mps": float(lin_sum.item()) / n, "ang_vel_error_radps": float(ang_sum.item()) / n,
            "counted_samples": int(n),
            "falls_per_env_minute": float(falls.item()) / env.num_envs / (steps * env.dt / 60.0),
            "eval_steps": steps, "eval_envs": env.num_envs}


def write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        json.dump(data, f, indent=2, default=lambda o: dataclasses.asdict(o) if dataclasses.is_dataclass(o) else str(o))

