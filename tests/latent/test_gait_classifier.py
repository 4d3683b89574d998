"""Foot-contact gait classifier: phase relations of the four feet name the gait, at any cadence."""

import numpy as np
import pytest
import torch

from tools.latent.gait_classifier import GaitClassifier, contact_features

OFFSETS = {"trot": (0.0, 0.5, 0.5, 0.0), "pace": (0.0, 0.5, 0.0, 0.5), "bound": (0.0, 0.0, 0.5, 0.5)}  # FR FL RR RL


def schedule(gait, n, T, period, duty=0.55, dt=0.02, seed=0):
    """(n, T, 4) contacts of a periodic gait, random start phase, 5 % of the steps flipped (sensor noise)."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) * dt
    start = rng.random((n, 1, 1))
    ph = (t[None, :, None] / period + np.asarray(OFFSETS[gait])[None, None] + start) % 1.0
    c = ph < duty
    flip = rng.random(c.shape) < 0.05
    return torch.as_tensor(c ^ flip)


@pytest.fixture(scope="module")
def clf():
    return GaitClassifier.fit({g: schedule(g, 64, 50, 0.3, seed=i) for i, g in enumerate(OFFSETS)}, 0.02)


def test_each_gait_recognized_at_another_cadence(clf):
    for g in OFFSETS:
        pred = clf.predict(schedule(g, 32, 50, period=0.42, seed=9))
        assert (pred == clf.names.index(g)).float().mean() > 0.9, g


def test_standing_and_one_leg_lifted_are_no_gait(clf):
    stand = torch.ones(4, 50, 4, dtype=torch.bool)
    assert (clf.predict(stand) == -1).all()
    three = schedule("trot", 4, 50, 0.3)
    three[..., 2] = True  # RR never lifts
    assert (clf.predict(three) == -1).all()


def test_features_of_an_ideal_trot():
    f, stepping = contact_features(schedule("trot", 2, 60, 0.3, duty=0.5, seed=3).float(), 0.02)
    assert stepping.all()
    assert (f[:, 0] > 0.6).all() and (f[:, 1] < -0.3).all() and (f[:, 2] < -0.3).all()


def test_rollout_majority_and_round_trip(clf, tmp_path):
    roll = torch.cat([schedule("pace", 3, 200, 0.3, seed=5), schedule("bound", 3, 200, 0.3, seed=6)])
    label, share = clf.classify_rollout(roll.float())
    names = [clf.names[i] for i in label.tolist()]
    assert names == ["pace"] * 3 + ["bound"] * 3
    assert torch.all(share.sum(-1) <= 1 + 1e-6)
    clf.save(tmp_path / "c.json")
    again = GaitClassifier.load(tmp_path / "c.json")
    assert torch.equal(again.predict(roll[:, :50]), clf.predict(roll[:, :50]))
    with pytest.raises(ValueError, match="shorter than the classifier window"):
        clf.classify_rollout(roll[:, :10].float())
    with pytest.raises(ValueError, match=r"\(batch, T, 4\)"):
        clf.predict(roll[0])


def test_contact_windows_stay_inside_one_data_piece(tmp_path):
    from tools.latent import CLASSIFIER_WINDOW, contact_windows

    assert CLASSIFIER_WINDOW == 50
    contact = np.arange(30 * 4, dtype=np.float32).reshape(30, 4)
    np.savez(tmp_path / "go1_trot.npz", foot_contact=contact, episode=np.repeat([0, 1], [18, 12]), gait=np.array("trot"))
    windows = contact_windows(tmp_path, 8)
    # stride 2: piece 0 (18 steps) gives starts 0..10 (6), piece 1 (12 steps) starts 0..4 (3)
    assert set(windows) == {"trot"} and windows["trot"].shape == (9, 8, 4)
    assert torch.equal(windows["trot"][6], torch.as_tensor(contact[18:26]))
