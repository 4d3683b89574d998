"""Faults injected into training runs: their folders, checkpoints, evaluation and health counters."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import threading
import time
from pathlib import Path

import pytest
import torch

from legged_lab.envs.env import LeggedEnv
from legged_lab.mdp import terminations
from legged_lab.runner import Runner, load_run_cfg, make_env, run_dir
from legged_lab.train import main

TASK = "velocity-go1"
TINY = [f"task={TASK}", "device=cpu", "env.num_envs=2", "agent.max_iterations=1", "agent.num_steps_per_env=2",
        "eval_steps=0", "seed=1"]


def _cli(argv: list[str]) -> tuple[int, str]:
    """``main(argv)`` in-process: its exit code and what it printed to stderr."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
    except SystemExit as e:
        code = e.code
    except Exception as e:  # noqa: BLE001 - the callers classify what escaped
        return None, f"{err.getvalue()}\nTraceback: {type(e).__name__}: {e}"
    return code, err.getvalue()


def _runs(log_root: Path) -> list[Path]:
    folder = log_root / TASK
    return sorted(folder.iterdir()) if folder.is_dir() else []


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory) -> Path:
    """A run folder of 2 iterations with model_0.pt and model_1.pt (read only: copy it to change it)."""
    root = tmp_path_factory.mktemp("trained")
    code, err = _cli([*TINY, "agent.max_iterations=2", "agent.save_interval=1", f"log_root={root}"])
    assert code == 0, err
    (run,) = _runs(root)
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_0.pt", "model_1.pt"]
    return run


def _copy_run(run: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "old_run"
    shutil.copytree(run, copy)
    return copy


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


# --- lost data ------------------------------------------------------------------------------------

class _Killed(BaseException):
    """What a SIGKILL midway through torch.save would leave: a half-written file, then nothing runs."""


def _always_fallen(env):
    return torch.ones(env.num_envs, dtype=torch.bool, device=env.device)


# --- silent wrong results -------------------------------------------------------------------------

def test_an_added_mass_that_leaves_no_mass_is_refused(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "env.events.base_mass.params.added_mass_range=[-100,-50]",
                                  f"log_root={tmp_path}"], "added_mass_range", "kg", "base")
    assert _runs(tmp_path) == []


def test_a_negative_friction_range_is_refused(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "env.events.ground_friction.params.friction_range=[-0.5,0.2]",
                                  f"log_root={tmp_path}"], "friction_range", ">= 0")


def test_a_negative_observation_clip_is_refused(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "env.observations.policy.terms.base_lin_vel.clip=-1.0",
                                  f"log_root={tmp_path}"], "env.observations.policy.terms.base_lin_vel.clip",
                           "positive")


# --- tracebacks instead of errors ------------------------------------------------------------------

def test_a_huge_num_envs_is_refused_naming_the_range(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, f"env.num_envs={10**12}", f"log_root={tmp_path}"], "env.num_envs", "<=")


def test_a_huge_seed_is_refused_naming_the_range(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, f"seed={2**70}", f"log_root={tmp_path}"], "seed", "<=")


def test_a_bad_joint_pattern_is_refused_naming_it(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "robot.kp={'[': 30.0}", f"log_root={tmp_path}"],
                           "env.robot.kp", "'['", "regular expression")


def test_a_robot_with_no_joints_is_refused_at_build(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "robot.joint_names=[]", f"log_root={tmp_path}"], "env.robot.joint_names")
    assert _runs(tmp_path) == []


def test_a_missing_robot_model_file_is_named(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "robot.model_file=no_such_robot.xml", f"log_root={tmp_path}"],
                           "env.robot.model_file", "no_such_robot.xml")


def test_a_binary_calibration_file_is_named(fault, tmp_path):
    path = tmp_path / "weights.bin"
    path.write_bytes(bytes(range(256)) * 8)
    fault.expect_cli_error(main, [*TINY, f"robot.calibration={path}", f"log_root={tmp_path}"],
                           "weights.bin", "calibrated.yaml", "YAML")


