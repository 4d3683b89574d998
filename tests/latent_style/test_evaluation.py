"""tasks.latent_style.evaluation on the committed latent-style policy (results.json["policy"]): the gait
scores of every commanded gait, and the gait following the style code when it switches."""

import json
from pathlib import Path

import pytest

from tasks.latent_style.evaluation import evaluate_policy, evaluate_switch

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def checkpoint():
    results = json.loads((ROOT / "experiments/latent/results.json").read_text())["policy"]
    path = ROOT / results["results_dir"] / "latent_style_go1.pt"
    if not results["meets_issue_bar"]:
        pytest.fail(f"results.json[policy] ({path}) does not meet the bar; nothing to switch")
    return str(path)


def test_the_committed_policy_changes_gait_with_its_style_code(checkpoint):
    # 2 s per gait: 1 s settles, the classifier's 1 s window scores the rest.
    res = evaluate_switch(checkpoint, "trot@0;pace@2", steps=200, num_envs=2)
    assert res["falls"] == 0 and res["num_envs"] == 2
    for seg, gait in zip(res["segments"], ("trot", "pace"), strict=True):
        assert seg["gait"] == gait
        shares = [seg[g] for g in ("bound", "pace", "trot", "none")]
        assert sum(shares) == pytest.approx(1.0, abs=1e-5) and min(shares) >= 0.0
        assert seg["own_gait_share_min"] <= seg[gait] + 1e-6
        assert seg[gait] > 0.5, res  # the switch, not only the first gait


def test_policy_scores_cover_every_gait_and_add_up(checkpoint):
    res = evaluate_policy(checkpoint, num_envs=3, steps=110, settle_s=0.5, device="cpu")
    gaits = res["gaits"]
    assert set(gaits) == {"bound", "pace", "trot"} and res["num_envs"] == 3 and res["steps"] == 110
    for g in gaits:
        assert 0.0 <= res[f"gait_recognition_rate/{g}"] <= 1.0 and 0.0 <= res[f"fall_rate/{g}"] <= 1.0
        shares = [res[f"confusion/{g}/{c}"] for c in (*gaits, "none")]
        assert sum(shares) == pytest.approx(1.0, abs=1e-5)
        assert res[f"vel_error_mps/{g}"] >= 0.0 and res[f"motion_distance/{g}"] >= 0.0
    assert res["gait_recognition_rate_min"] == min(res[f"gait_recognition_rate/{g}"] for g in gaits)
    with pytest.raises(ValueError, match="need at least"):
        evaluate_policy(checkpoint, num_envs=3, steps=60, settle_s=0.5, device="cpu")
