"""experiments/latent/gpu_run.sh continues one training over several calls (the GPU session's plan),
checked with its CPU smoke settings: a call without evaluation, then one that resumes and evaluates."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _run(out: Path, **env) -> subprocess.CompletedProcess:
    full = {**os.environ, "OUT": str(out), "SMOKE": "1", "PYTHON": sys.executable, "TMPDIR": str(out.parent), **env}
    return subprocess.run(["bash", "experiments/latent/gpu_run.sh"], cwd=ROOT, env=full, capture_output=True,
                          text=True, timeout=900)


def test_a_training_continues_over_calls_and_is_added_up(tmp_path):
    out = tmp_path / "latent"
    first = _run(out, EVAL="0")
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    assert not (out / "policy_eval.json").exists() and (out / "bench_planner.json").exists()
    second = _run(out, RESUME="1")
    assert second.returncode == 0, second.stdout[-2000:] + second.stderr[-2000:]
    log = (out / "train.log").read_text()
    assert log.count("trained 2 iterations") == 2 and "resumed from" in log
    parts = json.loads((out / "summary_part1.json").read_text())
    last = json.loads((out / "summary.json").read_text())
    assert parts["start_iteration"] == 0 and last["start_iteration"] == 1 and last["resumed_from"]
    assert json.loads((out / "timing.json").read_text())["checkpoint"] == "model_2.pt"
    evaluation = json.loads((out / "policy_eval.json").read_text())
    assert set(evaluation["gaits"]) == {"bound", "pace", "trot"}


def test_resuming_without_a_checkpoint_says_what_is_missing(tmp_path):
    run = _run(tmp_path / "none", RESUME="1")
    assert run.returncode == 2 and "latent_style_go1.pt is missing" in run.stderr
    run = _run(tmp_path / "none", RESUME="1", RESUME_FROM=str(tmp_path / "absent.pt"))
    assert run.returncode == 2 and "no such checkpoint" in run.stderr
