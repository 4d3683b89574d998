"""tasks.mimoc.evaluation: each run's files found in the first folder that holds them, a refusal
when there is nothing to evaluate, time to threshold, and the summaries and tables."""

import json

import pytest

from tasks.mimoc import evaluation as ev


def write_run(folder, tag, errors, iterations=None):
    """A run's summary and per-iteration metrics (velocity error ``errors[i]`` at iteration i)."""
    folder.mkdir(parents=True, exist_ok=True)
    n = len(errors) if iterations is None else iterations
    (folder / f"{tag}_summary.json").write_text(json.dumps(
        {"iterations": n, "wall_time_s": 2.0 * n, "num_envs": 4096, "gpu": "X", "env_steps_per_s": 1e5,
         "final_eval_deterministic": {"vel_rms_error_mps": errors[-1]}}))
    rows = [{"iteration": i, "wall_time_s": 2.0 * i, "vel_rms_error_mps": e, "mean_episode_length": 300} for i, e in enumerate(errors)]
    (folder / f"{tag}_metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")


def test_nothing_to_evaluate_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    for folders in ([tmp_path / "absent"], [tmp_path / "empty"]):
        with pytest.raises(ValueError, match=r"--results: no \{tag\}_summary.json for any of --tags go1,mini_cheetah"):
            ev.run_folders(folders, ["go1", "mini_cheetah"])
    with pytest.raises(ValueError, match="absent: not a folder; .*empty: nothing to evaluate"):
        ev.run_folders([tmp_path / "absent", tmp_path / "empty"], ["go1"])


def test_each_run_is_read_from_the_first_folder_that_holds_it(tmp_path):
    write_run(tmp_path / "a", "go1_no_torque", [0.4, 0.3])
    write_run(tmp_path / "b", "go1", [0.4, 0.2, 0.05])
    write_run(tmp_path / "b", "go1_no_torque", [0.9])
    found = ev.run_folders([tmp_path / "a", tmp_path / "b"], ["go1", "go1_no_torque", "go1_term"])
    assert found == {"go1": tmp_path / "b", "go1_no_torque": tmp_path / "a"}
    results = {"training": {"go1": {}, "go1_no_torque": {}}}
    with pytest.raises(ValueError, match=r"no go1_metrics.jsonl in .*a \(R has these runs\); name every run's folder"):
        ev.metrics_of(results, [tmp_path / "a"], "R")
    metrics = ev.metrics_of(results, [tmp_path / "a", tmp_path / "b"], "R")
    assert [r["vel_rms_error_mps"] for r in metrics["go1_no_torque"]] == [0.4, 0.3]
    assert len(metrics["go1"]) == 3


def test_time_to_threshold_comes_from_the_snapshot_curve(tmp_path):
    write_run(tmp_path, "go1", [0.5, 0.3, 0.12, 0.09, 0.08])
    summary = json.loads((tmp_path / "go1_summary.json").read_text())
    rows = ev.read_metrics(tmp_path / "go1_metrics.jsonl")
    curve = [{"iteration": 0, "wall_time_s": 0.0, "vel_rms_error_mps": 0.43},
             {"iteration": 2, "wall_time_s": 4.0, "vel_rms_error_mps": 0.099},
             {"iteration": 4, "wall_time_s": 8.0, "vel_rms_error_mps": 0.07}]
    r = ev.training_record("go1", summary, rows, curve)
    assert (r["robot"], r["variant"], r["task"]) == ("go1", "torque_term", "mimoc-go1")
    assert r["iterations"] == 3 and r["wall_time_s"] == 4.0 and r["reached_threshold"]
    assert r["vel_rms_error_mps"] == 0.07 and r["iterations_total"] == 5
    assert r["training_metric_first_below"] == {"iteration": 4, "wall_time_s": 6.0}
    never = ev.training_record("go1", summary, rows[:2], curve[:1])
    assert never["iterations"] is None and not never["reached_threshold"] and never["training_metric_first_below"] is None


def comparison_row(vel):
    row = {"vel_rms_error_mps": vel, "yaw_rate_rms_error_radps": 0.1, "falls": 1, "minutes": 1.0, "falls_per_min": 1.0,
           "torque_rms_Nm": 6.0, "torque_rate_rms_Nm_per_s": 400.0, "grf_z_peak_N": [200.0, 210.0, 190.0, 205.0]}
    return {"no_push": row, "push": dict(row, vel_rms_error_mps=vel + 0.01)}


def test_summaries_and_tables():
    record = {"robot": "go1", "variant": "torque_term", "gpu": "X", "num_envs": 4096, "iterations": 3, "wall_time_s": 4.0,
              "vel_rms_error_mps": 0.07, "reached_threshold": True, "iterations_total": 5, "wall_time_total_s": 10.0,
              "training_metric_first_below": None}
    out = {"source": "S", "label": "L", "training": {"go1": record},
           "comparison": {"go1": {"train": {"mimoc_torque_term": comparison_row(0.07), "mpc": comparison_row(0.06)}}}}
    ev.summarize(out, ["go1"], note="no GPU")
    assert out["per_robot"]["go1"]["torque_term"]["iterations"] == 3
    assert out["per_robot"]["mini_cheetah"]["torque_term"]["status"] == "not trained here: no GPU"
    assert out["ablation_torque_term"]["train"]["mimoc_torque_term"]["vel_rms_error_under_pushes_mps"] == pytest.approx(0.08)
    assert set(out["mpc_comparison"]["go1"]["train"]) == {"mimoc_torque_term", "mpc"}
    text = ev.tables(out)
    assert text.startswith("Source: S (L)\n")
    assert "| go1 | X | 4096 | 3 | 4.0 | 0.070 | - | 5 / 10.0 |" in text
    assert "| go1 | train | mpc | 0.060 | 0.100 | 1 (1.00) | 0.070 | 6.00 | 400 | 210 |" in text
