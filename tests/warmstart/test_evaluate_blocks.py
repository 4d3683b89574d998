"""The benchmark's harness: setups plan a block of commands back to back, the rollouts come after."""

import json

import numpy as np
import pytest

from tools.warmstart import evaluate as ev


@pytest.fixture(autouse=True)
def _interpreted(monkeypatch):
    # compiling the jump NLP takes about a minute; the interpreted solver solves the same
    monkeypatch.setenv("TRAJOPT_COMPILE", "0")


def _heuristic_net(tmp_path, seeds=(1_000_004, 1_000_005, 1_000_006)):
    """A network fitted (briefly) to the heuristic guesses of a few commands: cheap, and near them."""
    from tools.trajopt.heuristic import initialize
    from tools.trajopt.model import load
    from tools.trajopt.schedule import Schedule
    from tools.warmstart.encoding import Layout
    from tools.warmstart.network import train
    from tools.warmstart.sampling import as_array, command_for_seed

    model, schedule = load("mini_cheetah"), Schedule()
    layout = Layout(schedule, model.n_joints)
    cmds = [command_for_seed(s) for s in seeds]
    x = np.stack([as_array(c) for c in cmds])
    y = np.stack([layout.encode(initialize(model, c, schedule).guess) for c in cmds])
    net, _ = train(x, y, epochs=2, seed=0, meta={"robot": "mini_cheetah"})
    path = tmp_path / "net.pt"
    net.save(str(path))
    return path


def test_each_setup_plans_its_block_before_any_rollout(monkeypatch):
    events = []
    monkeypatch.setattr(ev, "_plan", lambda setup, seed: events.append(("plan", setup, seed)) or {"seed": seed})
    monkeypatch.setattr(ev, "_verify", lambda row: events.append(("verify", row["seed"])) or row)
    out = ev._block((("heuristic", "direct"), [7, 8]))
    assert events == [("plan", "heuristic", 7), ("plan", "heuristic", 8), ("plan", "direct", 7), ("plan", "direct", 8),
                      ("verify", 7), ("verify", 8), ("verify", 7), ("verify", 8)]
    assert [[r["seed"] for r in rows] for rows in out] == [[7, 8], [7, 8]]


def test_evaluate_writes_every_setup_and_resumes(tmp_path):
    net = _heuristic_net(tmp_path)
    bench = tmp_path / "bench"
    # two flat commands whose heuristic plans land (in the benchmark's rows too)
    results = ev.evaluate(str(net), str(bench), count=2, first=1_000_004, workers=1, setups=("heuristic", "direct"))
    assert [r["setup"] for r in results] == [ev.LABELS["heuristic"], ev.LABELS["direct"]]
    rows = {}
    for setup in ("heuristic", "direct"):
        (path,) = bench.glob(f"{setup}_[0-9]*.json")
        rows[setup] = json.loads(path.read_text())
        assert [r["seed"] for r in rows[setup]] == [1_000_004, 1_000_005]
        for r in rows[setup]:
            assert "trajectory" not in r and isinstance(r["jump_success"], bool) and r["cpu_seconds"] > 0
    heuristic = rows["heuristic"]
    assert all(r["opt_success"] and r["jump_success"] for r in heuristic) and all(r["iterations"] > 0 for r in heuristic)
    assert results[0]["speedup"] == 1.0 and results[0]["expected_ms_per_success"] > 0
    stamps = {p: p.stat().st_mtime for p in bench.glob("*_[0-9]*.json")}
    ev.run_setups(str(net), str(bench), ("heuristic", "direct"), [1_000_004, 1_000_005], workers=1, progress=False)
    assert {p: p.stat().st_mtime for p in stamps} == stamps  # every chunk on disk: nothing solved again
