"""The warm-start network keeps its normalization through save / load, and the trajectory encoding round-trips."""

import numpy as np
import pytest

from tools.trajopt.schedule import Schedule
from tools.warmstart.encoding import FIELDS, Layout
from tools.warmstart.network import Normalizer, WarmStartNet, train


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
