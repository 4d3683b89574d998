"""experiments/bench/solver_work.py and solver_cap.py on a few CPU worlds: what they count agrees
with MuJoCo's own iteration counts, and a cap at the model's limit changes nothing."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

from legged_lab.runner import load_run_cfg

BENCH = Path(__file__).resolve().parents[2] / "experiments" / "bench"


def load(name: str):
    # The scripts run as `python experiments/bench/NAME.py`, which puts their folder on the path:
    # action_cost and solver_cap import their rollout helpers from solver_work there.
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_solver_work_counts_the_largest_world_and_moves_under_random_actions(tmp_path):
    decimation = load_run_cfg(["task=velocity-go1"]).env.decimation
    out = tmp_path / "work.json"
    result = load("solver_work").main(["--tasks", "velocity-go1", "--num-envs", "4", "--steps", "4",
                                       "--action-std", "0", "1", "--out", str(out)])
    assert json.loads(out.read_text()) == result
    still, moving = result["rows"]
    assert (still["action_std"], moving["action_std"]) == (0.0, 1.0)
    for row in (still, moving):
        assert row["physics_steps"] == 4 * decimation
        # the batch's count per step is its largest world's: never below the mean over worlds
        assert row["iterations_max_over_worlds"]["mean"] >= row["iterations_mean_over_worlds"] > 0
        assert 0 <= row["world_steps_over_20_iterations"] <= row["world_steps_over_10_iterations"] <= 1


def test_solver_cap_at_the_model_limit_changes_nothing_and_a_tight_cap_binds(tmp_path):
    module = load("solver_cap")
    model, states = module.record_states("velocity-go1", num_envs=2, steps=3, action_std=1.0, every=5)
    assert states["qvel"].shape == (2 * 3 * 5 // 5, model.nv) and states["ctrl"].shape[1] == model.nu
    reference, used = module.step_once(model, states, int(model.opt.iterations))
    again, _ = module.step_once(model, states, int(model.opt.iterations))
    np.testing.assert_array_equal(reference, again)  # C MuJoCo from a stored state is deterministic
    assert (used >= 1).all() and np.isfinite(reference).all()

    out = tmp_path / "cap.json"
    result = module.main(["--num-envs", "2", "--steps", "3", "--caps", "1", "100", "--out", str(out)])
    assert json.loads(out.read_text()) == result
    at_limit, tight = result["caps"]["100"], result["caps"]["1"]
    assert at_limit["states_where_the_cap_binds"] == 0
    assert at_limit["joint_vel_error_radps"]["max"] == 0 and at_limit["base_lin_vel_error_mps"]["max"] == 0
    assert tight["states_where_the_cap_binds"] > 0 and tight["joint_vel_error_radps"]["max"] > 0


def test_action_cost_splits_the_step_and_applies_the_overrides(tmp_path):
    module = load("action_cost")
    out = tmp_path / "cost.json"
    result = module.main(["--num-envs", "2", "--steps", "3", "--action-std", "0", "1", "--out", str(out)])
    assert json.loads(out.read_text()) == result and [r["action_std"] for r in result["rows"]] == [0.0, 1.0]
    for row in result["rows"]:
        assert 0 < row["physics_ms"] < row["env_step_ms"] and row["rest_ms"] > 0
        assert row["solver_iterations_largest_world_mean"] >= 1
    capped = module.main(["--num-envs", "2", "--steps", "3", "--action-std", "1", "--out", str(out),
                          "--overrides", "env.scene.solver_iterations=1"])
    assert capped["rows"][0]["solver_iterations_largest_world_mean"] == 1  # the cap reached the model
    assert "--overrides env.scene.solver_iterations=1" in capped["command"]
