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
