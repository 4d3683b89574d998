"""Refining a dataset: every command solved again from the network start, in the dataset's format."""

import json

import numpy as np
import pytest

from tools.warmstart import dataset, refine
from tools.warmstart.network import train


@pytest.fixture(autouse=True)
def _interpreted(monkeypatch):
    # compiling the jump NLP takes about a minute; the interpreted solver solves the same
    monkeypatch.setenv("TRAJOPT_COMPILE", "0")


def test_refine_resolves_every_seed_from_the_network(tmp_path):
    src, out = tmp_path / "data", tmp_path / "refined"
    dataset.generate(str(src), range(0, 3), workers=1, chunk=2, progress=False)
    rows = dataset.load(str(src), kept_only=False)
    ok = rows["opt_success"]
    assert ok.sum() >= 2, "fewer than two of the first three seeds converged"
    net, _ = train(rows["command"][ok].astype(np.float64), rows["traj"][ok].astype(np.float64), epochs=3, seed=0,
                   meta={"robot": "mini_cheetah"})
    net_path = tmp_path / "net.pt"
    net.save(str(net_path))

    counts = refine.refine(str(src), str(net_path), str(out), workers=1, chunk=2, progress=False,
                           new_seeds=range(100, 101), obstacle_fraction=1.0)
    assert counts["attempted"] == 4 and counts["skipped"] == 0
    new = dataset.load(str(out), kept_only=False)
    assert list(new["seed"]) == [0, 1, 2, 100]
    np.testing.assert_array_equal(new["command"][:3], rows["command"])  # the same commands, solved again
    assert new["command"][3, 2] > 0  # the new seed is an obstacle command
    assert new["traj"].shape == (4, rows["traj"].shape[1])
    kept = dataset.load(str(out))
    assert np.all(kept["opt_success"] & kept["sim_success"])
    meta = json.loads((out / "meta.json").read_text())
    assert meta["refined_from"]["net"] == str(net_path) and meta["refined_from"]["ipopt_options"] == {}
    assert {"first_seed": 100, "last_seed": 100, "obstacle_fraction": 1.0, "start": "network"} in meta["runs"]

    again = refine.refine(str(src), str(net_path), str(out), workers=1, progress=False, new_seeds=range(100, 101),
                          obstacle_fraction=1.0)
    assert again["attempted"] == 0 and again["skipped"] == 4  # resumable
    # only the new seeds solved, the source rows copied as they are
    only_new = refine.refine(str(src), str(net_path), str(tmp_path / "r3"), workers=1, progress=False,
                             new_seeds=range(101, 102), obstacle_fraction=1.0, min_height=0.06, resolve=False)
    assert only_new["attempted"] == 1
    r3 = dataset.load(str(tmp_path / "r3"), kept_only=False)
    assert list(r3["seed"]) == [0, 1, 2, 101] and r3["command"][3, 2] >= 0.06
    np.testing.assert_array_equal(r3["traj"][:3], rows["traj"])
    with pytest.raises(ValueError, match="differ"):
        refine.refine(str(src), str(net_path), str(src), workers=1, progress=False)
    with pytest.raises(ValueError, match="overlap"):
        refine.refine(str(src), str(net_path), str(tmp_path / "r2"), workers=1, progress=False, new_seeds=range(2, 4))
