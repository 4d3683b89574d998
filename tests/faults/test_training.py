"""Faults injected into training runs: their folders, checkpoints, evaluation and health counters."""

from __future__ import annotations

import io
import json
import shutil
import threading
import time
from pathlib import Path

import pytest
import torch
from fault_cli import run_cli

from legged_lab.envs.env import LeggedEnv
from legged_lab.mdp import terminations
from legged_lab.runner import Runner, load_run_cfg, make_env, run_dir
from legged_lab.train import main

TASK = "velocity-go1"
TINY = [f"task={TASK}", "device=cpu", "env.num_envs=2", "agent.max_iterations=1", "agent.num_steps_per_env=2",
        "eval_steps=0", "seed=1"]


def _cli(argv: list[str]) -> tuple[int | None, str]:
    """``main(argv)`` in-process: its exit code and what it printed to stderr (with any escaped exception)."""
    code, err, escaped = run_cli(main, argv)
    return code, err + (f"\nTraceback: {type(escaped).__name__}: {escaped}" if escaped is not None else "")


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

def test_runs_started_in_the_same_second_get_folders_of_their_own(fault, tmp_path, monkeypatch):
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    monkeypatch.setattr(time, "strftime", lambda *a: stamp)  # all in one second, however slow the machine
    cfg = load_run_cfg([f"task={TASK}", f"log_root={tmp_path}"])
    start, folders = threading.Barrier(6), []

    def start_run():
        start.wait()
        folders.append(run_dir(cfg))

    threads = [threading.Thread(target=start_run) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    made = {f for f in folders if f.is_dir()}
    fault.check(len(made) == 6 and len(set(folders)) == 6, "data_lost",
                f"6 concurrent runs got {len(set(folders))} folders, {len(made)} made: {sorted(map(str, folders))}")


class _Killed(BaseException):
    """What a SIGKILL midway through torch.save would leave: a half-written file, then nothing runs."""


def test_a_checkpoint_save_killed_midway_leaves_no_truncated_checkpoint(fault, tmp_path, monkeypatch):
    cfg = load_run_cfg([*TINY, f"log_root={tmp_path}"])
    env = make_env(cfg)
    runner = Runner(env, cfg.agent, str(tmp_path), "cpu", TASK)
    real_save = torch.save

    def save_half(obj, f, *args, **kwargs):
        buffer = io.BytesIO()
        real_save(obj, buffer, *args, **kwargs)
        with open(f, "wb") as out:
            out.write(buffer.getvalue()[: buffer.tell() // 2])
        raise _Killed

    monkeypatch.setattr(torch, "save", save_half)
    with pytest.raises(_Killed):
        runner.save(str(tmp_path / "model_3.pt"))
    monkeypatch.undo()
    left = sorted(p.name for p in tmp_path.glob("model_*.pt"))
    fault.check(left == [], "data_lost", f"a save killed midway left {left} for resume=RUN to pick")


def test_resume_from_a_run_skips_its_truncated_last_checkpoint(fault, trained_run, tmp_path):
    run = _copy_run(trained_run, tmp_path)
    _truncate(run / "model_1.pt")
    code, err = _cli([*TINY, f"resume={run}", f"log_root={tmp_path / 'logs'}"])
    runs = _runs(tmp_path / "logs")
    summary = json.loads((runs[0] / "summary.json").read_text()) if code == 0 and runs else {}
    ok = (code == 0 and summary.get("resumed_from", "").endswith("model_0.pt")
          and "warning" in err and "model_1.pt" in err)
    fault.check(ok, "data_lost", f"exit {code}, resumed from {summary.get('resumed_from')!r}: {err[-300:]}")


def _always_fallen(env):
    return torch.ones(env.num_envs, dtype=torch.bool, device=env.device)


def test_an_evaluation_that_counts_no_step_still_writes_the_summary(fault, tmp_path, monkeypatch):
    # Every world falls at every step, so none lives the 1 s after a reset that a step needs to count.
    monkeypatch.setattr(terminations, "illegal_contact", _always_fallen)
    code, err = _cli([*TINY, "eval_steps=60", f"log_root={tmp_path}"])
    runs = _runs(tmp_path)
    summary_file = runs[0] / "summary.json" if runs else None
    evaluation = json.loads(summary_file.read_text()).get("eval", {}) if summary_file and summary_file.is_file() else {}
    ok = code == 0 and evaluation.get("counted_samples") == 0 and evaluation.get("falls_per_env_minute", 0) > 0
    fault.check(ok, "data_lost", f"exit {code}, eval {evaluation}: {err[-300:]}")


# --- silent wrong results -------------------------------------------------------------------------


def test_worlds_that_keep_going_nonfinite_stop_the_training(fault, tmp_path, monkeypatch):
    def every_world_blows_up(env):
        return torch.ones(env.num_envs, dtype=torch.bool, device=env.device)

    monkeypatch.setattr(LeggedEnv, "_nonfinite_worlds", every_world_blows_up)
    fault.expect_cli_error(main, [*TINY, "agent.max_iterations=3", f"log_root={tmp_path}"],
                           "non-finite", "iteration")


def test_nan_actions_are_counted_in_the_health_counters(fault):
    cfg = load_run_cfg([*TINY])
    env = make_env(cfg)
    actions = torch.full((env.num_envs, env.num_actions), float("nan"))
    actions[0, :] = 0.0  # one healthy world
    for _ in range(3):
        env.step(actions)
    health = env.check_health()
    fault.check(health.get("nonfinite_actions") == 3 * (env.num_envs - 1), "silent_wrong",
                f"3 steps of {env.num_envs - 1} NaN-action worlds counted as {health}")


# --- tracebacks instead of errors ------------------------------------------------------------------


def test_a_log_root_that_cannot_be_written_is_refused_before_training(fault):
    # As root os.access says yes to /proc, but nothing can be made there.
    fault.expect_cli_error(main, [*TINY, "log_root=/proc/legged_lab_logs"], "log_root", "/proc")


def test_resume_from_nan_weights_is_refused_before_the_run_folder(fault, trained_run, tmp_path):
    state = torch.load(trained_run / "model_1.pt", weights_only=False)
    key = next(k for k in state["actor_state_dict"] if k.endswith("weight"))
    state["actor_state_dict"][key][0, 0] = float("nan")
    path = tmp_path / "nan_weights.pt"
    torch.save(state, path)
    code, err = _cli([*TINY, f"resume={path}", f"log_root={tmp_path / 'logs'}"])
    left = _runs(tmp_path / "logs")
    if code == 0 or "Traceback" in err:
        fault.record("silent_wrong" if code == 0 else "traceback", f"exit {code}: {err[-300:]}")
    ok = "error:" in err and "nan_weights.pt" in err and "NaN" in err and key in err and not left
    fault.check(ok, "data_lost" if left else "silent_wrong", f"exit {code}, run folders left {left}: {err[-300:]}",
                good_category="clear_error")
