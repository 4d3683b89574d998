"""``python -m legged_lab.bench`` on the CPU: the figures it writes and how they relate."""

import json
import math

import torch

from legged_lab import bench
from legged_lab.envs.env import COMPILED_PARTS
from legged_lab.runner import load_run_cfg, make_env
from tools.bench import bench_row, merge_rows, mjlab_comparison, training_result, update_section


def test_bench_writes_consistent_figures(tmp_path):
    rc = bench.main(["task=velocity-go1", "env.num_envs=4", "device=cpu", "repeats=3", "bench_steps=3",
                     "agent.num_steps_per_env=4", f"out={tmp_path}"])
    assert rc == 0
    result = json.loads((tmp_path / "bench_velocity-go1_4_cpu_eager.json").read_text())
    assert (tmp_path / "bench_velocity-go1_4_cpu_eager.md").exists()
    for key in ("raw_physics_steps_per_s", "raw_physics_standalone_steps_per_s", "env_steps_per_s",
                "env_physics_steps_per_s", "overhead_ratio", "ppo_env_steps_per_s", "ppo_collect_s", "ppo_learn_s"):
        assert result[key] > 0, key
    assert result["env_physics_steps_per_s"] == result["env_steps_per_s"] * result["decimation"]
    pairs = [e * result["decimation"] / r for e, r in
             zip(result["repeats"]["env_steps_per_s"], result["repeats"]["raw_physics_steps_per_s"])]
    assert len(pairs) == 3 and result["repeats"]["overhead_ratio"] == pairs
    assert result["overhead_ratio"] == sorted(pairs)[1]  # the median pair, not the ratio of the medians
    # No bound on the ratio itself: the env block and the physics block are timed separately, so on a
    # loaded machine one pair can exceed 1 while the others are near 0.5.
    assert all(p > 0 and math.isfinite(p) for p in pairs)
    assert "velocity-go1" in result["command"] and result["versions"]["torch"]
    assert result["step_compiled"] == []  # torch.compile fuses the step only on CUDA
    # the env's steps are part of the collection, which is more than them (the policy runs too)
    assert 0 < result["ppo_collect_env_step_s"] < result["ppo_collect_s"]
    assert abs(result["ppo_env_ms_per_env_step"] - 1e3 * result["ppo_collect_env_step_s"] / 4) < 1e-9


def test_physics_in_env_times_every_physics_launch_and_restores_the_step():
    cfg = load_run_cfg(["task=velocity-go1", "env.num_envs=2", "device=cpu"])
    env = make_env(cfg)
    launches = []
    original = env.sim.physics_step
    env.sim.physics_step = lambda: (launches.append(1), original())[1]
    rates = bench.physics_in_env(env, steps=3, repeats=2)
    assert len(launches) == 2 * 3 * env.decimation
    assert len(rates) == 2 and all(r > 0 and torch.isfinite(torch.tensor(r)) for r in rates)
    del env.sim.physics_step
    bench.physics_in_env(env, steps=1, repeats=1)
    assert "physics_step" not in vars(env.sim)  # the timing wrapper is gone afterwards


def test_bench_rejects_bad_repeat_counts(capsys, tmp_path):
    # Both are checked before the env is built: zero repeats would end in a median of nothing, and a word
    # would raise from int().
    assert bench.main(["task=velocity-go1", "device=cpu", "repeats=0", f"out={tmp_path}"]) == 2
    assert "error: repeats: expected an integer > 0, got '0'" in capsys.readouterr().err
    assert bench.main(["task=velocity-go1", "device=cpu", "bench_steps=abc", f"out={tmp_path}"]) == 2
    assert "error: bench_steps: expected an integer > 0, got 'abc'" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
    (tmp_path / "results.json").write_text("{}")  # out= naming a file would fail only after the timing
    assert bench.main(["task=velocity-go1", "device=cpu", f"out={tmp_path / 'results.json'}"]) == 2
    assert "error: out: " in capsys.readouterr().err
    assert (tmp_path / "results.json").read_text() == "{}"
    assert bench.main(["task=mimoc-go1", "device=cpu", "env.commands.width=wide", f"out={tmp_path}"]) == 2
    assert "error: env.commands.width: expected 'term' or 'element'" in capsys.readouterr().err


def _result(task="velocity-go1", num_envs=4096, rate=1e5, command_extra="", compiled=COMPILED_PARTS):
    return {"task": task, "num_envs": num_envs, "device": "cuda:0", "gpu": "GPU X", "step_captured": True,
            "capture_mode": "whole", "step_compiled": list(compiled), "env_steps_per_s": rate,
            "versions": {"torch": "2"}, "command": f"python -m legged_lab.bench task={task} {command_extra}"}


def test_bench_row_labels_the_figures_and_keeps_them_exactly():
    row = bench_row(_result(command_extra="env.scene.solver_iterations=20 out=out/x"), "abc1234", "2026-01-02")
    assert (row["step"], row["torch_compile"], row["settings"]) == ("whole", "all", ["env.scene.solver_iterations=20"])
    assert row["env_steps_per_s"] == 1e5 and "command" not in row and "versions" not in row
    assert row["provenance"] == {"commit": "abc1234", "date": "2026-01-02", "device": "GPU X",
                                 "command": "python -m legged_lab.bench task=velocity-go1 env.scene.solver_iterations=20 "
                                            "out=out/x", "versions": {"torch": "2"}}
    eager = _result(compiled=()) | {"step_captured": False, "gpu": "", "cpu": "x86_64", "cpu_count": 2}
    assert bench_row(eager, "c", "d")["step"] == "eager" and bench_row(eager, "c", "d")["torch_compile"] == "none"
    assert bench_row(eager, "c", "d")["provenance"]["device"] == "cpu (x86_64, 2 cores)"


def test_merge_rows_replaces_the_same_measurement_in_place_and_appends_new_ones():
    old = [bench_row(_result(num_envs=n, rate=1.0), "old", "d") for n in (4096, 8192)]
    new = [bench_row(_result(num_envs=n, rate=2.0), "new", "d") for n in (8192, 16384)]
    capped = bench_row(_result(num_envs=4096, command_extra="env.scene.solver_iterations=20"), "new", "d")
    merged = merge_rows(old, new + [capped])
    assert [(r["num_envs"], r["provenance"]["commit"]) for r in merged] == [
        (4096, "old"), (8192, "new"), (16384, "new"), (4096, "new")]


def test_mjlab_comparison_and_sections(tmp_path):
    mjlab = {"task": "M", "num_envs": 4096, "decimation": 4, "physics_timestep_s": 0.005, "mjlab_env_steps_per_s": 2e5,
             "repeats": [2e5], "gpu": "GPU X", "device": "cuda", "command": "mjlab_bench.py", "versions": {}}
    comparison = mjlab_comparison(mjlab, _result(rate=6e5), "abc", "2026-01-02")
    assert comparison["ours_over_mjlab_env_steps"] == 3.0 and comparison["provenance"]["device"] == "GPU X"
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"what": "w", "bench": [1]}))
    update_section(path, "mjlab", comparison)
    assert json.loads(path.read_text()) == {"what": "w", "bench": [1], "mjlab": comparison}
    assert list(update_section(path, "bench", [2])) == ["what", "bench", "mjlab"]


def test_training_result_finds_the_first_iteration_under_the_error():
    summary = {"task": "velocity-go1", "iterations": 3, "wall_time_s": 30.04, "env_steps_per_s": 1000.4,
               "num_envs": 8, "gpu": "GPU X",
               "eval": {"lin_vel_error_mps": 0.05, "ang_vel_error_radps": 0.06, "falls_per_env_minute": 0.0},
               "history": [{"iteration": i, "lin_vel_error_mps": e, "wall_time_s": 10.0 * i}
                           for i, e in enumerate((0.5, 0.19, 0.1))]}
    result = training_result(summary)
    assert result["first_iteration_train_error_below_0.2"] == 1 and result["time_to_train_error_below_0.2_s"] == 10.0
    assert (result["wall_time_s"], result["env_steps_per_s"]) == (30.0, 1000)
    assert result["train_lin_vel_error_last_iteration_mps"] == 0.1
    assert training_result(summary | {"history": summary["history"][:1]})["time_to_train_error_below_0.2_s"] is None
    # an evaluation that counted no step reports null errors, and so does the result
    nothing = {"lin_vel_error_mps": None, "ang_vel_error_radps": None, "falls_per_env_minute": 60.0}
    assert training_result(summary | {"eval": nothing})["lin_vel_error_mps"] is None


def _linear_policy(path, obs_dim: int, act_dim: int, seed: int = 0):
    """A one-Gemm ONNX policy of the given sizes (weights small, so its actions stay in range)."""
    import numpy as np
    import onnx
    from onnx import TensorProto, helper

    rng = np.random.default_rng(seed)
    weights = [onnx.numpy_helper.from_array((0.05 * rng.normal(size=s)).astype(np.float32), n)
               for n, s in (("w", (act_dim, obs_dim)), ("b", (act_dim,)))]
    graph = helper.make_graph([helper.make_node("Gemm", ["obs", "w", "b"], ["actions"], transB=1)], "policy",
                              [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", obs_dim])],
                              [helper.make_tensor_value_info("actions", TensorProto.FLOAT, ["batch", act_dim])], weights)
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), path)
    return path


def test_bench_times_each_action_source_and_splits_the_ppo_iteration(tmp_path):
    policy = _linear_policy(tmp_path / "policy.onnx", 48, 12)
    out = tmp_path / "out"
    assert bench.main(["task=velocity-go1", "env.num_envs=4", "device=cpu", "repeats=2", "bench_steps=3",
                       "agent.num_steps_per_env=4", f"policy={policy}", f"out={out}"]) == 0
    result = json.loads((out / "bench_velocity-go1_4_cpu_eager.json").read_text())
    by_action = result["env_steps_per_s_by_action"]
    assert list(by_action) == ["zero", "gaussian", "policy"]
    for name, rates in by_action.items():
        assert rates["env_steps_per_s"] > 0 and rates["raw_physics_steps_per_s"] > 0, name
        assert len(result["repeats"]["by_action"][name]["overhead_ratio"]) == 2
    # the top-level figures are the zero source's
    assert result["env_steps_per_s"] == by_action["zero"]["env_steps_per_s"]
    agent = load_run_cfg(["task=velocity-go1"]).agent
    assert result["ppo_update_minibatches"] == agent.algorithm.num_learning_epochs * agent.algorithm.num_mini_batches
    for row in result["repeats"]["ppo"]:
        parts = row["collect_env_step_s"] + row["collect_inference_s"] + row["collect_storage_s"]
        assert 0 < parts <= row["collect_s"] * 1.05  # rsl-rl's own timer brackets the parts
        assert 0 < row["minibatch_s"] * row["minibatches"] <= row["update_s"] * 1.5
        assert row["update_s"] <= row["learn_s"] * 1.05


def test_bench_refuses_a_policy_that_does_not_fit_the_task(capsys, tmp_path):
    policy = _linear_policy(tmp_path / "small.onnx", 48, 3)
    assert bench.main(["task=velocity-go1", "env.num_envs=2", "device=cpu", f"policy={policy}",
                       f"out={tmp_path / 'out'}"]) == 2
    err = capsys.readouterr().err
    assert "small.onnx" in err and "expected (2, 12)" in err
    assert bench.main(["task=velocity-go1", "device=cpu", "actions=zero,walk", f"out={tmp_path / 'out'}"]) == 2
    assert "unknown source(s) ['walk']" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
