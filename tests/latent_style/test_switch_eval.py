"""experiments/latent/switch_eval.py on the committed latent-style policy (results.json["policy"]): the
gait follows the forced style code when it switches, and the per-segment shares add up."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_policy_changes_gait_with_its_style_code(experiment_script, tmp_path):
    results = json.loads((ROOT / "experiments/latent/results.json").read_text())["policy"]
    checkpoint = ROOT / results["results_dir"] / "latent_style_go1.pt"
    if not results["meets_issue_bar"]:
        pytest.fail(f"results.json[policy] ({checkpoint}) does not meet the issue's bar; nothing to switch")
    switch = experiment_script("experiments/latent/switch_eval.py")
    out = tmp_path / "switch.json"
    # 2 s per gait: 1 s settles, the classifier's 1 s window scores the rest.
    assert switch.main(["--checkpoint", str(checkpoint), "--schedule", "trot@0;pace@2", "--steps", "200",
                        "--num-envs", "2", "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["falls"] == 0 and res["num_envs"] == 2
    for seg, gait in zip(res["segments"], ("trot", "pace"), strict=True):
        assert seg["gait"] == gait
        shares = [seg[g] for g in ("bound", "pace", "trot", "none")]
        assert sum(shares) == pytest.approx(1.0, abs=1e-5) and min(shares) >= 0.0
        assert seg["own_gait_share_min"] <= seg[gait] + 1e-6
        assert seg[gait] > 0.5, res  # the switch, not only the first gait
