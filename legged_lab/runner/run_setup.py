"""What a run is made of before it trains or plays: the run config from ``key=value`` arguments,
its help text, the env it builds, and the folder and files it writes."""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
import yaml

from legged_lab import registry
from legged_lab.agent import AgentCfg, agent_error
from legged_lab.config import ConfigError, apply_overrides, parse_overrides, to_dict
from legged_lab.envs.cfg import EnvCfg, config_error
from legged_lab.envs.env import LeggedEnv
from legged_lab.runner.checkpoint import check_checkpoint_file, latest_checkpoint
from legged_lab.runner.distributed import distributed_rank
from legged_lab.sim.simulation import resolve_device

ALIASES = {"robot": "env.robot"}
MAX_NUM_ENVS = 2**20
"""More worlds than one device holds: each takes tens of kB of physics buffers."""
MAX_SEED = 2**32 - 1
"""The largest seed every random generator of a run (torch, numpy, Warp) takes."""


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
    if cfg.env.num_envs > MAX_NUM_ENVS:
        raise ConfigError(f"env.num_envs: expected 1 <= num_envs <= {MAX_NUM_ENVS} (worlds on one device), "
                          f"got {cfg.env.num_envs}")
    if not 0 <= cfg.seed <= MAX_SEED:
        raise ConfigError(f"seed: expected an integer with 0 <= seed <= {MAX_SEED}, got {cfg.seed}")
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
    _check_robot_files(cfg)
    return cfg


def _check_robot_files(cfg: RunCfg) -> None:
    """The robot's model file and its calibration, read before anything is built."""
    try:
        cfg.env.robot.model_path()
    except FileNotFoundError as e:
        key = "model_package" if isinstance(e.__cause__, ModuleNotFoundError) else "model_file"
        raise ConfigError(f"env.robot.{key}: {e}") from None
    if cfg.env.robot.calibration:
        if not Path(cfg.env.robot.calibration).is_file():
            raise ConfigError(f"robot.calibration: file {cfg.env.robot.calibration!r} not found")
        from legged_lab.calibration import CalibrationError, load_calibration

        try:  # read again when the model is built; here so that a bad file stops before the env exists
            load_calibration(cfg.env.robot.calibration, cfg.env.robot)
        except CalibrationError as e:
            raise ConfigError(f"robot.calibration: {e}") from None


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


def run_dir(cfg: RunCfg, create: bool = True) -> Path:
    """A new run folder ``log_root/TASK/DATE_TIME[_RUN_NAME]``, made here (``create``) so that it is
    this run's alone: a run started in the same second as another gets ``_2``, ``_3``, ... after
    the name. Making it is atomic, so this holds for concurrent runs too."""
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    name = stamp + (f"_{cfg.run_name}" if cfg.run_name else "")
    parent = Path(cfg.log_root) / cfg.task
    if not create:
        return parent / name
    parent.mkdir(parents=True, exist_ok=True)
    for n in itertools.count(1):
        folder = parent / (name if n == 1 else f"{name}_{n}")
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        return folder
    raise AssertionError("unreachable")


def save_config(cfg: RunCfg, directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "config.yaml", "w") as f:
        yaml.safe_dump(to_dict(cfg), f, sort_keys=False)


def write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        json.dump(data, f, indent=2, default=lambda o: dataclasses.asdict(o) if dataclasses.is_dataclass(o) else str(o))
