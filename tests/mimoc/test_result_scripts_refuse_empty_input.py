"""The scripts that fold a GPU run into the committed results refuse a folder without the run's
files, rather than replacing the committed tables with empty ones."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_mimoc_evaluate_writes_nothing_without_runs(tmp_path, capsys, experiment_script):
    evaluate = experiment_script("experiments/mimoc/evaluate.py")
    (tmp_path / "empty").mkdir()
    for results in (tmp_path / "absent", tmp_path / "empty"):
        assert evaluate.main(["--results", str(results), "--dest", str(tmp_path / "dest")]) == 2
        assert "error: --results: no {tag}_summary.json" in capsys.readouterr().err
    assert not (tmp_path / "dest").exists()


def test_latent_process_gpu_leaves_results_json_alone(tmp_path, capsys, experiment_script):
    process_gpu = experiment_script("experiments/latent/process_gpu.py")
    committed = ROOT / "experiments/latent/results.json"
    before = committed.read_bytes()
    assert process_gpu.main(["--results", str(tmp_path)]) == 2
    assert "lacks policy_eval.json, summary.json" in capsys.readouterr().err
    assert committed.read_bytes() == before


def test_latent_process_gpu_adds_up_a_training_continued_over_calls(tmp_path, experiment_script):
    import json

    process_gpu = experiment_script("experiments/latent/process_gpu.py")
    calls = [(650, 480.0, 130e3), (600, 430.0, 140e3), (10, 8.0, 100e3)]
    names = ["summary_part1.json", "summary_part2.json", "summary.json"]
    for name, (iterations, wall, rate) in zip(names, calls):
        (tmp_path / name).write_text(json.dumps({"iterations": iterations, "wall_time_s": wall,
                                                 "env_steps_per_s": rate, "num_envs": 4096, "gpu": "X"}))
    totals = process_gpu.train_totals(tmp_path, json.loads((tmp_path / "summary.json").read_text()))
    assert totals["iterations"] == 1260 and totals["calls"] == 3
    assert totals["iterations_per_call"] == [650, 600, 10]
    assert abs(totals["wall_time_s"] - 918.0) < 1e-9
    steps = 480.0 * 130e3 + 430.0 * 140e3 + 8.0 * 100e3
    assert abs(totals["env_steps_per_s"] - steps / 918.0) < 1e-6


def test_mimoc_plots_only_reads_each_run_from_the_folder_that_holds_it(tmp_path, capsys, experiment_script):
    """Session 34's results name a run of session 32 (go1) and one of its own (go1_no_torque):
    --plots-only redraws them from both folders, and names the run it cannot find in one."""
    evaluate = experiment_script("experiments/mimoc/evaluate.py")
    s32, s34 = ROOT / "experiments/mimoc/gpu_2026-12-21_s32/run", ROOT / "experiments/mimoc/gpu_2026-12-21_s34/run"
    dest = tmp_path / "dest"
    assert evaluate.main(["--plots-only", "--results", str(s34), "--dest", str(dest)]) == 2
    assert "results.json does not exist" in capsys.readouterr().err
    dest.mkdir()
    committed = ROOT / "experiments/mimoc/gpu_2026-12-21_s34/results.json"
    (dest / "results.json").write_bytes(committed.read_bytes())
    assert evaluate.main(["--plots-only", "--results", str(s34), "--dest", str(dest)]) == 2
    assert "no go1_metrics.jsonl in" in capsys.readouterr().err
    assert not (dest / "plots").exists()
    assert evaluate.main(["--plots-only", "--results", str(s34), str(s32), "--dest", str(dest)]) == 0
    assert (dest / "plots/training.png").stat().st_size > 10_000
    assert (dest / "results.json").read_bytes() == committed.read_bytes()  # redrawn, not rewritten
