"""tools.warmstart.compare: a rerun with the same plans reports none changed; a changed plan is named."""

import json

import pytest

from tools.warmstart.__main__ import main
from tools.warmstart.compare import compare, load_rows


def _row(seed, iterations=3, cpu_seconds=0.01, jump_success=True):
    return {"seed": seed, "status": "Solve_Succeeded", "iterations": iterations, "opt_success": True,
            "jump_success": jump_success, "cpu_seconds": cpu_seconds, "seconds": cpu_seconds}


def _bench(path, scale=1.0, network_iterations=None):
    """Row files as ``evaluate`` writes them: heuristic (10x slower) and network, seeds 1..4 in two chunks."""
    path.mkdir()
    for setup, base in (("heuristic", 0.1), ("network", 0.01)):
        for first in (1, 3):
            rows = [_row(s, 30 if setup == "heuristic" else (network_iterations or {}).get(s, 3), base * scale * s,
                         jump_success=s != 4) for s in (first, first + 1)]
            (path / f"{setup}_{first:07d}.json").write_text(json.dumps(rows))
    (path / "results.json").write_text("[]")  # evaluate's summary beside the rows: not a row file
    return path


def test_same_plans_slower_machine(tmp_path):
    old, new = _bench(tmp_path / "old"), _bench(tmp_path / "new", scale=2.0)
    out = compare(load_rows(str(old)), load_rows(str(new)))
    assert out["commands_with_another_plan"] == 0 and out["same_plan_commands"] == 4
    for setup in out["per_setup"].values():
        assert setup["other_plan"] == 0 and setup["median_cpu_time_ratio_new_over_old"] == pytest.approx(2.0)
    assert out["same_plan_subset"]["old"]["speedup"] == pytest.approx(out["same_plan_subset"]["new"]["speedup"])
    assert out["same_plan_subset"]["new"]["heuristic_mean_ms"] == pytest.approx(500.0)


def test_a_changed_plan_is_named_and_left_out_of_the_subset(tmp_path):
    old, new = _bench(tmp_path / "old"), _bench(tmp_path / "new", network_iterations={2: 4})
    out = compare(load_rows(str(old)), load_rows(str(new)))
    assert out["per_setup"]["network"]["other_plan_seeds"] == [2] and out["per_setup"]["heuristic"]["other_plan"] == 0
    assert out["commands_with_another_plan"] == 1 and out["same_plan_commands"] == 3


def test_a_subset_of_the_old_run_compares_and_missing_rows_refuse(tmp_path):
    old = load_rows(str(_bench(tmp_path / "old")))
    new = {setup: {s: r for s, r in rows.items() if s <= 2} for setup, rows in old.items()}
    assert compare(old, new)["same_plan_commands"] == 2
    with pytest.raises(ValueError, match=r"no heuristic row for seeds \[3, 4\]"):
        compare(new, old)


def test_cli_writes_the_comparison_and_refuses_an_empty_folder(tmp_path, capsys):
    old, new = _bench(tmp_path / "old"), _bench(tmp_path / "new")
    out = tmp_path / "cmp.json"
    assert main(["compare", f"old={old}", f"new={new}", f"out={out}"]) == 0
    assert json.loads(out.read_text())["commands_with_another_plan"] == 0
    (tmp_path / "empty").mkdir()
    assert main(["compare", f"old={tmp_path / 'empty'}", f"new={new}"]) == 2
    assert "no row files" in capsys.readouterr().err
