"""End-to-end runs of the real pipeline (replay, screening, CMA-ES, holdout test) on short
synthetic recordings with reduced budgets: each effect type is identified on its own, and a
clean recording gives no effects."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tools.calibrate.diagnose import Options, calibrate

ROOT = Path(__file__).resolve().parents[2]

SMALL = dict(seg_len=250, n_fit_segments=8, n_screen_segments=4, n_cma_segments=4, n_holdout_segments=10,
             cma_popsize=6, cma_maxiter=5, top_candidates=1, max_effects=1, chunk=32, floating_scale=1.0)

# case name -> recording length, s (effects that need the slower parts of the excitation get more)
FIXED = {"coulomb_friction": 8.0, "viscous_damping": 8.0, "armature": 8.0, "motor_strength": 8.0,
         "pd_gain_scale": 8.0, "torque_speed_limit": 20.0, "actuator_latency": 20.0}


def _check(result, truth):
    d = result.diagnosis
    got = {e["type"]: e for e in d["effects"]}
    assert list(got) == [t["type"] for t in truth], (d["effects"], d["rejected"])
    for t in truth:
        assert sorted(got[t["type"]]["joints"]) == sorted(t["joints"])
    assert d["metric"]["calibrated"]["holdout"] < d["metric"]["nominal"]["holdout"]


@pytest.mark.parametrize("name", list(FIXED))
def test_fixed_base_effect_identified(synth_case, name):
    case = synth_case(name, FIXED[name])
    res = calibrate(case["fit"], case["holdout"], None, Options(**SMALL), log=lambda m: None)
    _check(res, case["truth"])


def test_backlash_identified(synth_case):
    """Backlash from the synth generator (its own numpy implementation of the lagging motor-side
    play) is found on the right joint with the training actuator's model of the same physics."""
    case = synth_case("backlash", 16.0)
    opts = Options(**{**SMALL, "n_fit_segments": 12, "n_cma_segments": 6, "n_holdout_segments": 24})
    res = calibrate(case["fit"], case["holdout"], None, opts, log=lambda m: None)
    _check(res, case["truth"])
    assert res.diagnosis["effects"][0]["params"]["RL_thigh_joint"] == pytest.approx(0.03, rel=0.2)


@pytest.mark.parametrize("name", ["payload", "foot_friction", "encoder_offset"])
def test_floating_base_effect_identified(synth_case, name):
    case = synth_case(name, 8.0)
    opts = Options(**{**SMALL, "n_fit_segments": 6, "n_screen_segments": 3, "n_cma_segments": 4,
                      "n_holdout_segments": 6, "types": ("payload", "foot_friction", "encoder_offset")})
    res = calibrate(case["fit"], case["holdout"], None, opts, log=lambda m: None)
    _check(res, case["truth"])


def test_clean_recording_gives_no_effects_cli(synth_case, tmp_path):
    """Through the CLI, with the 25 % self-holdout: exit 0, the contract's files, no effects."""
    case = synth_case("null", 10.0)
    r = subprocess.run([sys.executable, "-m", "tools.calibrate", case["fit"][0], "--out", str(tmp_path), "--quiet"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / "diagnosis.json").read_text())
    assert d["effects"] == [] and d["format_version"] == "1.1" and d["robot"] == "go1"
    assert "last 25%" in d["recordings"]["holdout"][0]
    assert (tmp_path / "calibrated.yaml").exists() and (tmp_path / "report.md").exists()
    for key in ("nominal", "calibrated"):
        assert set(d["metric"][key]) == {"fit", "holdout"}
        # the nominal model of a clean recording is distributionally indistinguishable from it
        assert abs(d["distributional"][key]["mmd2_mean"]) < 0.02
        assert abs(d["distributional"][key]["window_mmd2"]) < 0.02
