"""tools.bench.training: scaling efficiency from two training summaries, and clear errors."""

import json

import pytest

from tools.bench import fold_scaling, load_summary


def _summary(rate, world, err):
    return {"task": "velocity-go1", "gpu": "X", "num_envs": 4096, "world_size": world, "iterations": 100,
            "wall_time_s": 60.0, "env_steps_per_s": rate, "eval": {"lin_vel_error_mps": err}}


def test_efficiency_is_multi_rate_over_n_times_one_rate(tmp_path):
    (tmp_path / "one_gpu.json").write_text(json.dumps(_summary(100e3, 1, 0.12)))
    (tmp_path / "ranks_2.json").write_text(json.dumps(_summary(180e3, 2, 0.13)))
    result = fold_scaling(tmp_path)
    assert result["n_gpus"] == 2 and result["scaling_efficiency"] == pytest.approx(0.9)
    assert result["one_gpu_lin_vel_error_mps"] == 0.12 and result["multi_gpu_lin_vel_error_mps"] == 0.13


def test_missing_or_malformed_summary_names_the_file(tmp_path):
    with pytest.raises(ValueError, match="one_gpu.json is missing"):
        fold_scaling(tmp_path)
    (tmp_path / "one_gpu.json").write_text(json.dumps({"env_steps_per_s": 1.0}))
    with pytest.raises(ValueError, match="one_gpu.json has no 'world_size'"):
        fold_scaling(tmp_path)
    (tmp_path / "one_gpu.json").write_text("{")
    with pytest.raises(ValueError, match="one_gpu.json is not JSON"):
        load_summary(tmp_path / "one_gpu.json")
    (tmp_path / "one_gpu.json").write_text(json.dumps(_summary(100e3, 1, 0.12)))
    with pytest.raises(ValueError, match="exactly one ranks_N.json, found 0"):
        fold_scaling(tmp_path)
