"""The summary reads each setup's own chunk files (``network_*`` must not take ``network_primal``'s)
and computes the per-kind table from the rows."""

import json

from tools.warmstart import evaluate as ev
from tools.warmstart.sampling import command_for_seed


def _rows(seeds, ms, jump):
    return [{"seed": s, "seconds": ms / 1e3, "cpu_seconds": ms / 1e3, "opt_success": True, "jump_success": jump,
             "status": "Solve_Succeeded", "iterations": 3, "reason": ""} for s in seeds]


def test_setups_with_a_common_prefix_stay_apart(tmp_path):
    seeds = list(range(1_000_000, 1_000_010))
    (tmp_path / "heuristic_1000000.json").write_text(json.dumps(_rows(seeds, 100.0, True)))
    (tmp_path / "network_1000000.json").write_text(json.dumps(_rows(seeds, 10.0, True)))
    (tmp_path / "network_primal_1000000.json").write_text(json.dumps(_rows(seeds, 20.0, False)))
    res = {r["setup"]: r for r in ev.summarize(str(tmp_path), seeds, ("heuristic", "network", "network_primal"))}
    net = res[ev.LABELS["network"]]
    assert net["n_commands"] == 10 and net["mean_solve_ms"] == 10.0 and net["jump_success_rate"] == 1.0
    assert abs(net["speedup"] - 10.0) < 1e-9
    assert res[ev.LABELS["network_primal"]]["expected_ms_per_success"] is None  # no success at all
    n_obst = sum(command_for_seed(s).has_obstacle for s in seeds)
    kinds = [net.get("flat_commands"), net.get("obstacle_commands")]
    assert sum(k["n"] for k in kinds if k) == 10 and (net.get("obstacle_commands") or {"n": 0})["n"] == n_obst
    table = ev.kind_table_md(list(res.values()))
    assert f"flat ({10 - n_obst})" in table and "unbounded" in table
