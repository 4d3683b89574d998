"""``python -m legged_lab.bench`` on the CPU: the figures it writes and how they relate."""

import json
import math

import torch

from legged_lab import bench
from legged_lab.runner import load_run_cfg, make_env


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
    # loaded machine one pair can exceed 1 (CI once measured 1.32 beside 0.49 and 0.50).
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
