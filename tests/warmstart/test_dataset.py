"""Dataset generation writes whole shards, resumes by skipping finished seeds, and loads what it kept."""

import numpy as np

from tools.warmstart import dataset
from tools.warmstart.sampling import NAMES, as_array, command_for_seed


def test_commands_are_seeded_and_valid():
    a, b = command_for_seed(5), command_for_seed(5)
    assert a == b and a != command_for_seed(6)
    cmds = np.stack([as_array(command_for_seed(s)) for s in range(200)])
    assert cmds.shape == (200, len(NAMES))
    assert (cmds[:, 2] > 0).any() and (cmds[:, 2] == 0).any()  # with and without obstacle


def test_generate_resumes(tmp_path):
    out = tmp_path / "data"
    first = dataset.generate(str(out), range(0, 2), workers=1, chunk=1, progress=False)
    assert first["attempted"] == 2 and first["skipped"] == 0
    assert sorted(dataset.done_seeds(str(out))) == [0, 1]
    again = dataset.generate(str(out), range(0, 3), workers=1, chunk=1, progress=False)
    assert again["attempted"] == 1 and again["skipped"] == 2
    every = dataset.load(str(out), kept_only=False)
    assert list(every["seed"]) == [0, 1, 2]
    kept = dataset.load(str(out))
    assert np.all(kept["opt_success"] & kept["sim_success"])
    assert kept["traj"].shape[1] == every["traj"].shape[1]


def test_obstacle_runs_take_seeds_of_their_own(tmp_path):
    """An obstacle-only run draws obstacle commands, is recorded in meta.json, and refuses seeds that
    an earlier run with another obstacle share produced (the same seed would mean another command)."""
    import json

    import pytest

    out = tmp_path / "data"
    dataset.generate(str(out), range(0, 1), workers=1, chunk=1, progress=False)
    dataset.generate(str(out), range(100, 101), workers=1, chunk=1, progress=False, obstacle_fraction=1.0)
    rows = dataset.load(str(out), kept_only=False)
    assert rows["command"][list(rows["seed"]).index(100), 2] > 0
    runs = json.loads((out / "meta.json").read_text())["runs"]
    assert {(r["first_seed"], r["obstacle_fraction"]) for r in runs} == {(0, 0.5), (100, 1.0)}
    with pytest.raises(ValueError, match="obstacle_fraction=0.5"):
        dataset.generate(str(out), range(0, 2), workers=1, chunk=1, progress=False, obstacle_fraction=1.0)
    with pytest.raises(ValueError, match="expected a share"):
        dataset.generate(str(out), range(200, 201), workers=1, progress=False, obstacle_fraction=1.5)


def test_min_height_raises_only_the_obstacles():
    """``min_height`` (training data aimed at high obstacles) keeps every other draw of the seed."""
    for s in range(30):
        assert command_for_seed(s) == command_for_seed(s, 0.5, 0.0)
        high = command_for_seed(s, 1.0, 0.05)
        assert 0.05 <= high.height <= 0.08
