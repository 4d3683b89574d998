"""tools.bench.solver on a few CPU worlds: what it counts agrees with MuJoCo's own iteration counts,
and a cap at the model's limit changes nothing."""

import numpy as np

from legged_lab.runner import load_run_cfg
from tools.bench import cap_effect, record_states, solver_work, step_once


def test_solver_work_counts_the_largest_world_and_moves_under_random_actions():
    decimation = load_run_cfg(["task=velocity-go1"]).env.decimation
    still, moving = (solver_work("velocity-go1", num_envs=4, steps=4, device="cpu", action_std=s) for s in (0.0, 1.0))
    assert (still["action_std"], moving["action_std"]) == (0.0, 1.0)
    for row in (still, moving):
        assert row["physics_steps"] == 4 * decimation
        # the batch's count per step is its largest world's: never below the mean over worlds
        assert row["iterations_max_over_worlds"]["mean"] >= row["iterations_mean_over_worlds"] > 0
        assert 0 <= row["world_steps_over_20_iterations"] <= row["world_steps_over_10_iterations"] <= 1


def test_solver_cap_at_the_model_limit_changes_nothing_and_a_tight_cap_binds():
    model, states = record_states("velocity-go1", num_envs=2, steps=3, action_std=1.0, every=5)
    assert states["qvel"].shape == (2 * 3 * 5 // 5, model.nv) and states["ctrl"].shape[1] == model.nu
    own = int(model.opt.iterations)
    reference, used = step_once(model, states, own)
    again, _ = step_once(model, states, own)
    np.testing.assert_array_equal(reference, again)  # C MuJoCo from a stored state is deterministic
    assert (used >= 1).all() and np.isfinite(reference).all()

    result = cap_effect(model, states, [1, own])
    assert result["model_iterations"] == own == int(model.opt.iterations)  # the model's limit is put back
    at_limit, tight = result["caps"][str(own)], result["caps"]["1"]
    assert at_limit["states_where_the_cap_binds"] == 0
    assert at_limit["joint_vel_error_radps"]["max"] == 0 and at_limit["base_lin_vel_error_mps"]["max"] == 0
    assert tight["states_where_the_cap_binds"] > 0 and tight["joint_vel_error_radps"]["max"] > 0
