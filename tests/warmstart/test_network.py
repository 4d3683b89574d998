"""The warm-start network keeps its normalization through save / load, and the trajectory encoding round-trips."""

import numpy as np
import pytest

from tools.trajopt.schedule import Schedule
from tools.warmstart.encoding import FIELDS, Layout
from tools.warmstart.network import (
    KindSplitNet,
    Normalizer,
    WarmStartNet,
    is_obstacle,
    load_net,
    train,
    train_by_kind,
)


def _data(n=64, d_out=30, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform([0.3, -0.3, 0.0, 0.3, -0.3], [0.45, 0.3, 0.08, 0.9, 0.3], size=(n, 5))
    w = rng.normal(size=(5, d_out))
    y = np.tanh(x @ w) * 10.0 + 100.0  # large offset and scale: normalization matters
    y[:, 0] = 3.0  # a constant output (start pose): unit scale, no division by zero
    return x, y


def test_normalizer_inverse():
    x, _ = _data()
    norm = Normalizer.fit(x)
    np.testing.assert_allclose(norm.denormalize(norm.normalize(x)), x, atol=1e-12)
    z = norm.normalize(x)
    np.testing.assert_allclose(z.mean(0), 0.0, atol=1e-9)
    np.testing.assert_allclose(z.std(0), 1.0, atol=1e-9)


def test_save_load_round_trip(tmp_path):
    x, y = _data()
    net, hist = train(x, y, epochs=30, batch=16, seed=0, meta={"robot": "mini_cheetah"})
    assert hist["best_val_mse"] < hist["val_mse"][0]  # it learned something
    path = tmp_path / "net.pt"
    net.save(str(path))
    loaded = WarmStartNet.load(str(path))
    for a, b in ((net.x_norm, loaded.x_norm), (net.y_norm, loaded.y_norm)):
        np.testing.assert_array_equal(a.mean, b.mean)
        np.testing.assert_array_equal(a.std, b.std)
        np.testing.assert_array_equal(a.const, b.const)
    assert loaded.meta["robot"] == "mini_cheetah"
    np.testing.assert_array_equal(loaded.predict(x), net.predict(x))
    # the numpy fast path equals the torch module (float32 weights) on raw commands
    np.testing.assert_allclose(loaded.predict(x[3]), loaded.predict_torch(x[3]), rtol=1e-4, atol=1e-3)
    # outputs are in raw units: near the data, not near 0 (the standardized scale)
    assert abs(loaded.predict(x).mean() - y.mean()) < 5.0
    np.testing.assert_array_equal(loaded.predict(x)[:, 0], 3.0)  # a constant output is reproduced exactly


def test_load_rejects_other_files(tmp_path):
    import torch

    bad = tmp_path / "bad.pt"
    torch.save({"weights": 1}, bad)
    with pytest.raises(ValueError, match="not a warm-start checkpoint"):
        WarmStartNet.load(str(bad))


def test_kind_split_net_dispatches_and_round_trips(tmp_path):
    """Each command goes to its kind's network, one at a time or in a batch, before and after save / load."""
    x, y = _data(n=80)
    x[::2, 2] = 0.0  # half the commands flat (obstacle height 0)
    y[x[:, 2] > 0] += 20.0  # the jump in the solutions at height 0 that one network would have to bend around
    net, hists = train_by_kind(x, y, epochs=20, batch=16, seed=0, meta={"robot": "mini_cheetah"})
    assert set(hists) == {"flat", "obstacle"} and all(np.isfinite(h["best_val_mse"]) for h in hists.values())
    obstacle = is_obstacle(x)
    assert obstacle.sum() == 40
    batch = net.predict(x)
    for i in (0, 1, 2, 3):
        kind = "obstacle" if obstacle[i] else "flat"
        np.testing.assert_array_equal(net.predict(x[i]), net.nets[kind].predict(x[i]))
        np.testing.assert_allclose(batch[i], net.predict(x[i]), rtol=1e-6, atol=1e-6)
    path = tmp_path / "split.pt"
    net.save(str(path))
    loaded = load_net(str(path))
    assert isinstance(loaded, KindSplitNet) and loaded.meta["robot"] == "mini_cheetah"
    np.testing.assert_array_equal(loaded.predict(x), batch)
    single, _ = train(x, y, epochs=2, seed=0)
    single.save(str(tmp_path / "single.pt"))
    assert isinstance(load_net(str(tmp_path / "single.pt")), WarmStartNet)
    with pytest.raises(ValueError, match="one network per kind"):
        KindSplitNet({"flat": single})
    with pytest.raises(ValueError, match="each kind needs at least 2"):
        train_by_kind(x[~obstacle], y[~obstacle], epochs=1)


def test_layout_round_trip():
    sched = Schedule()
    lay = Layout(sched)
    rng = np.random.default_rng(1)
    vec = rng.normal(size=lay.size)
    dt = np.full(sched.n_intervals, 0.05)
    traj = lay.decode(vec, dt)
    for name in FIELDS:
        assert getattr(traj, name).shape == lay.shapes[name]
    np.testing.assert_array_equal(lay.encode(traj), vec)
    with pytest.raises(ValueError, match="expected"):
        lay.decode(vec[:-1], dt)


def test_row_repeats_leave_rows_out():
    """Rows with repeat 0 never enter training: corrupted rows left out no longer spoil the fit."""
    x, y = _data(n=96)
    y_bad = y.copy()
    bad = np.arange(len(x)) % 4 == 0
    bad[np.random.default_rng(0).permutation(len(x))[:10]] = False  # train()'s held-out rows (seed 0) stay clean
    y_bad[bad] += 50.0  # an outlier offset on a quarter of the rows
    clean = ~bad
    errs = {}
    for name, repeats in (("all", None), ("left_out", np.where(bad, 0, 1))):
        net, hist = train(x, y_bad, epochs=150, batch=16, seed=0, row_repeats=repeats)
        errs[name] = float(((net.predict(x[clean]) - y[clean]) ** 2).mean())
        assert np.isfinite(hist["train_mse"]).all()
        assert sorted(hist["val_rows"]) == sorted(np.random.default_rng(0).permutation(len(x))[:10].tolist())
    assert errs["left_out"] < 0.05 * errs["all"], errs
    with pytest.raises(ValueError, match="row_repeats"):
        train(x, y, epochs=1, row_repeats=np.ones(len(x) - 1))
