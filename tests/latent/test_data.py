"""Window dataset: episode boundaries, feature layout, labels, normalization round trip."""

import json

import numpy as np
import pytest
import torch

from tools.latent.data import DataError, Normalizer, WindowDataset, load_episodes


def _steps_arrays(lengths, **extra):
    n = sum(lengths)
    return {"t": np.arange(n, dtype=np.float32), "pos": np.random.default_rng(0).normal(size=(n, 2, 3)),
            "base_pos": np.random.default_rng(1).normal(size=(n, 3)), **extra}


@pytest.mark.parametrize("fmt", ["starts", "lengths", "ids", "done"])
def test_windows_never_cross_episodes(fmt):
    lengths = [10, 4, 7, 12]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    ids = np.repeat(np.arange(len(lengths)), lengths)
    done = np.zeros(sum(lengths), bool)
    done[np.cumsum(lengths) - 1] = True
    extra = {"starts": {"episode_starts": starts}, "lengths": {"episode_lengths": np.array(lengths)},
             "ids": {"episode_id": ids}, "done": {"done": done}}[fmt]
    eps = load_episodes(None, "t", label_key=None, arrays=[_steps_arrays(lengths, **extra)])
    assert [len(f) for f in eps.feats] == lengths
    T = 5
    norm = Normalizer(np.zeros(1), np.ones(1), ["t"], [1])
    ds = WindowDataset(eps, T, norm)
    assert len(ds) == sum(L - T + 1 for L in lengths if L >= T)
    t = ds.batch(torch.arange(len(ds)))["x"][..., 0].numpy()  # (N,T) global step index
    assert np.all(np.diff(t, axis=1) == 1)  # consecutive steps
    ep_of = ids[t.astype(int)]
    assert np.all(ep_of == ep_of[:, :1])  # one episode per window


def test_features_flatten_derive_and_errors():
    a = _steps_arrays([6])
    eps = load_episodes(None, "pos,base_height", label_key=None, arrays=[a])
    assert eps.feature_names == ["pos", "base_height"] and eps.feature_dims == [6, 1]
    np.testing.assert_allclose(eps.feats[0][:, 6], a["base_pos"][:, 2], rtol=1e-6)
    np.testing.assert_allclose(eps.feats[0][:, :6], a["pos"].reshape(6, 6), rtol=1e-6)
    with pytest.raises(DataError, match="not found"):
        load_episodes(None, "nope", label_key=None, arrays=[a])


@pytest.mark.parametrize("suffix", [".npz", ".pt"])
def test_a_data_file_that_is_not_arrays_is_a_data_error(suffix, tmp_path):
    (tmp_path / f"junk{suffix}").write_text("not arrays")
    with pytest.raises(DataError, match=r"junk\.(npz|pt)'? ?(: not an \.npz| is not a dict of arrays)"):
        load_episodes(str(tmp_path / f"junk{suffix}"), "default")


def test_default_features_and_labels(toy_arrays):
    eps = load_episodes(None, "default", arrays=[toy_arrays])
    assert eps.feature_names == ["joint_pos", "joint_vel", "base_lin_vel_b", "base_height", "foot_pos"]
    assert sum(eps.feature_dims) == 12 + 12 + 3 + 1 + 12
    assert eps.label_names == sorted(["trot", "pace", "bound"])
    # ids are mapped through gait_names to the sorted global names
    names = toy_arrays["gait_names"]
    got = np.concatenate(eps.labels)
    assert [eps.label_names[i] for i in got[:50]] == [str(names[i]) for i in toy_arrays["gait"][:50]]


def test_file_level_labels_and_files(tmp_path):
    a = _steps_arrays([8, 8], episode_starts=np.array([0, 8]))
    b = _steps_arrays([9])
    np.savez(tmp_path / "a.npz", **a, metadata=json.dumps({"gait": "trot"}))
    torch.save({**{k: torch.as_tensor(v) for k, v in b.items()}, "gait": "pace"}, tmp_path / "b.pt")
    eps = load_episodes(str(tmp_path), "t")
    assert [len(f) for f in eps.feats] == [8, 8, 9]
    assert eps.label_names == ["pace", "trot"]
    assert [int(lab[0]) for lab in eps.labels] == [1, 1, 0]


def test_normalization_round_trip(tmp_path, toy_arrays):
    eps = load_episodes(None, "default", arrays=[toy_arrays])
    norm = Normalizer.fit(eps)
    x = np.concatenate(eps.feats)
    z = norm.normalize(x)
    np.testing.assert_allclose(z.mean(0), 0, atol=1e-4)
    np.testing.assert_allclose(z.std(0), 1, atol=1e-3)
    np.testing.assert_allclose(norm.denormalize(z), x, atol=1e-5)
    norm.save(tmp_path / "normalization.json")
    back = Normalizer.load(tmp_path / "normalization.json")
    xt = torch.as_tensor(x[:100])
    torch.testing.assert_close(back.denormalize(back.normalize(xt)), xt, atol=1e-5, rtol=0)
    np.testing.assert_array_equal(back.mean, norm.mean)
    np.testing.assert_array_equal(back.std, norm.std)
    assert back.feature_names == norm.feature_names and back.slices() == norm.slices()


def test_episode_split_is_by_whole_episode(toy_arrays):
    eps = load_episodes(None, "default", arrays=[toy_arrays])
    tr, va = eps.split(0.3, seed=0)
    assert len(tr) + len(va) == len(eps) and len(va) >= 1
    ids = {id(f) for f in tr.feats}
    assert not any(id(f) in ids for f in va.feats)


def test_feature_weights_scale_a_group_after_the_z_score(tmp_path):
    from tools.latent.config import parse_feature_weights

    a = _steps_arrays([40])
    eps = load_episodes(None, "pos,base_pos", label_key=None, arrays=[a])
    plain = Normalizer.fit(eps)
    weighted = Normalizer.fit(eps, parse_feature_weights("base_pos=3"))
    x = np.concatenate(eps.feats)
    z, zw = plain.normalize(x), weighted.normalize(x)
    np.testing.assert_allclose(zw[:, :6], z[:, :6], rtol=1e-6)  # pos (6 columns) untouched
    np.testing.assert_allclose(zw[:, 6:], 3 * z[:, 6:], rtol=1e-5)  # base_pos 3x: its squared error counts 9x
    weighted.save(tmp_path / "normalization.json")
    back = Normalizer.load(tmp_path / "normalization.json")
    assert back.feature_weights == {"base_pos": 3.0}
    np.testing.assert_array_equal(back.std, weighted.std)
    with pytest.raises(ValueError, match=r"feature_weights: \['foot_contact'\] not among the features"):
        Normalizer.fit(eps, {"foot_contact": 2.0})
