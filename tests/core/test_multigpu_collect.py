"""experiments/multigpu/collect.py: scaling efficiency from two training summaries, and clear errors."""

import importlib.util
import json
from pathlib import Path

import pytest

SPEC = importlib.util.spec_from_file_location("multigpu_collect",
                                              Path(__file__).parents[2] / "experiments/multigpu/collect.py")
collect = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(collect)


def _summary(rate, world, err):
    return {"task": "velocity-go1", "gpu": "X", "num_envs": 4096, "world_size": world, "iterations": 100,
            "wall_time_s": 60.0, "env_steps_per_s": rate, "eval": {"lin_vel_error_mps": err}}


def test_efficiency_is_multi_rate_over_n_times_one_rate(tmp_path):
    (tmp_path / "one_gpu.json").write_text(json.dumps(_summary(100e3, 1, 0.12)))
    (tmp_path / "ranks_2.json").write_text(json.dumps(_summary(180e3, 2, 0.13)))
    out = tmp_path / "results.json"
    assert collect.main([str(tmp_path), "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["n_gpus"] == 2 and result["scaling_efficiency"] == pytest.approx(0.9)
    assert result["one_gpu_lin_vel_error_mps"] == 0.12 and result["multi_gpu_lin_vel_error_mps"] == 0.13


def test_missing_or_malformed_summary_names_the_file(tmp_path):
    with pytest.raises(SystemExit, match="one_gpu.json is missing"):
        collect.fold(tmp_path)
    (tmp_path / "one_gpu.json").write_text(json.dumps({"env_steps_per_s": 1.0}))
    with pytest.raises(SystemExit, match="one_gpu.json has no 'world_size'"):
        collect.fold(tmp_path)
