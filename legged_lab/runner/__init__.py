"""What train and play share, one module per job:

- ``run_setup``: the run config (``RunCfg``, ``load_run_cfg``, ``help_text``), building the env
  (``make_env``), the run folder and its files (``run_dir``, ``save_config``, ``write_json``);
- ``ppo``: the rsl-rl ``Runner`` with its per-iteration hook and stop condition (``Iteration``,
  ``StopTraining``);
- ``checkpoint``: finding, checking and loading checkpoints, and a checkpoint's policy;
- ``export``: the metadata of an exported policy;
- ``distributed``: torchrun ranks;
- ``evaluation``: the velocity-tracking evaluation.

The names below are importable from ``legged_lab.runner`` itself too.
"""

from legged_lab.runner.checkpoint import (
    check_checkpoint_file,
    check_checkpoint_fits,
    latest_checkpoint,
    load_checkpoint,
    load_policy,
)
from legged_lab.runner.distributed import close_distributed, distributed_rank
from legged_lab.runner.evaluation import EVAL_SETTLE_S, evaluate_tracking
from legged_lab.runner.export import policy_metadata
from legged_lab.runner.ppo import Iteration, Runner, StopTraining
from legged_lab.runner.run_setup import (
    ALIASES,
    HELP_FLAGS,
    RunCfg,
    help_text,
    load_run_cfg,
    make_env,
    run_dir,
    save_config,
    write_json,
)

__all__ = [
    "ALIASES", "EVAL_SETTLE_S", "HELP_FLAGS", "Iteration", "RunCfg", "Runner", "StopTraining",
    "check_checkpoint_file", "check_checkpoint_fits", "close_distributed", "distributed_rank",
    "evaluate_tracking", "help_text", "latest_checkpoint", "load_checkpoint", "load_policy", "load_run_cfg",
    "make_env", "policy_metadata", "run_dir", "save_config", "write_json",
]
