"""The run comparison against the commit that holds the same rows finds no other plan and equal times."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "jump_warmstart"))


def test_compare_with_the_committed_rows():
    if subprocess.run(["git", "diff", "--quiet", "HEAD", "--", "experiments/jump_warmstart/bench"], cwd=ROOT).returncode:
        pytest.fail("bench/ differs from HEAD: commit the benchmark's rows first")
    import compare_runs

    out = compare_runs.compare("HEAD")
    assert out["commands_with_another_plan"] == 0 and out["same_plan_commands"] == 500
    for setup in out["per_setup"].values():
        assert setup["other_plan"] == 0 and setup["median_cpu_time_ratio_new_over_old"] == 1.0
    old, new = out["same_plan_subset"]["old"], out["same_plan_subset"]["new"]
    assert old == new and old["speedup"] > 1.0
    with pytest.raises(SystemExit, match="not in commit"):
        compare_runs.compare("4b825dc642cb6eb9a060e54bf8d69288fbee4904")  # git's empty tree
