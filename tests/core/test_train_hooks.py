"""legged_lab.train's hooks: a per-iteration callback, a stop condition and an evaluation, in one
short CPU training each."""

import json

from legged_lab.runner import load_run_cfg
from legged_lab.train import TrainHooks, train


def _cfg(tmp_path, iterations: int):
    return load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"agent.max_iterations={iterations}",
                         "agent.num_steps_per_env=2", f"log_root={tmp_path}", "eval_steps=0", "seed=1"])


def test_the_callback_sees_every_iteration_and_the_evaluation_runs(tmp_path):
    seen, started = [], []

    def record(it):
        assert it.env is it.runner.legged_env and "loss_dict" in it.stats
        seen.append(it.number)

    def evaluate(runner):
        return {"envs": runner.legged_env.num_envs, "iteration": runner.current_learning_iteration}

    hooks = TrainHooks(on_start=started.append, on_iteration=record, evaluate=evaluate)
    summary = train(_cfg(tmp_path, 2), hooks, log_dir=tmp_path / "run")
    assert seen == [0, 1] and len(started) == 1 and started[0].stopped_at is None
    assert summary["eval"] == {"envs": 2, "iteration": 1} and summary["iterations"] == 2
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["eval"] == summary["eval"]


def test_the_stop_condition_ends_training_after_its_iteration(tmp_path):
    seen, runners = [], []
    hooks = TrainHooks(on_start=runners.append, on_iteration=lambda it: seen.append(it.number),
                       should_stop=lambda it: it.number == 0)
    summary = train(_cfg(tmp_path, 3), hooks, log_dir=tmp_path / "run")
    assert seen == [0] and summary["iterations"] == 1 and "eval" not in summary
    assert runners[0].stopped_at == 0 and runners[0].stop_reason == "stop condition met"
    # the checkpoint of the last iteration that ran is saved
    assert (tmp_path / "run" / "model_0.pt").is_file()
