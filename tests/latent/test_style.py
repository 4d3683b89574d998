"""Style-model file: export from a cvae_prior checkpoint, load, plan, draw library codes."""

import pytest
import torch

from tools.latent import toy
from tools.latent.style import StyleModel, export_style
from tools.latent.train import train


@pytest.fixture(scope="module")
def style(tmp_path_factory):
    d = tmp_path_factory.mktemp("style")
    toy.write(d / "toy.npz", n_episodes=12, episode_len=120, seed=1)
    train({"model": "cvae_prior", "data": str(d / "toy.npz"), "out": str(d / "ck"), "window": 8, "hidden": 32,
           "steps": 5, "n_codes": 3, "n_classes": 5, "command_key": "command", "progress": False, "threads": 1,
           "device": "cpu", "val_every": 1000})
    stats = export_style(d / "ck", str(d / "toy.npz"), d / "s.pt", max_codes=4)
    return StyleModel.load(d / "s.pt"), stats, d


def test_plan_and_library_codes_are_one_hot_and_from_the_library(style):
    m, stats, _ = style
    assert m.gait_names == ["bound", "pace", "trot"] and set(stats) == set(m.gait_names)
    assert all(s["library_codes"] <= 4 for s in stats.values())
    code = m.plan(torch.randn(7, m.D), torch.randn(7, 3), K=4)
    assert code.shape == (7, m.n_codes, m.n_classes) and torch.equal(code.sum(-1), torch.ones(7, m.n_codes))
    with pytest.raises(ValueError, match="trained with a command"):
        m.plan(torch.randn(2, m.D))
    g = m.gait_index("pace")
    m.library_weights[g] = torch.tensor([0.0, 1.0, 0.0, 0.0])[: m.library_weights.shape[1]]
    draws = m.sample_library(torch.full((200,), g)).argmax(-1)
    assert (draws == m.library[g, 1]).all()  # zero-weight codes are never drawn
    with pytest.raises(ValueError, match="expected one of"):
        m.gait_index("gallop")


def test_encoder_logits_normalize_raw_windows(style):
    m, _, _ = style
    raw = m.mean + m.std * torch.randn(5, m.T, m.D)
    assert torch.allclose(m.encode_logits(raw), m.model.enc_logits((raw - m.mean) / m.std))


def test_not_a_style_file(style, tmp_path):
    torch.save({"state_dict": {}}, tmp_path / "x.pt")
    with pytest.raises(ValueError, match="not a style model file"):
        StyleModel.load(tmp_path / "x.pt")
    with pytest.raises(FileNotFoundError, match="not found"):
        StyleModel.load(tmp_path / "missing.pt")
    (tmp_path / "notes.pt").write_text("text, not a torch file")
    with pytest.raises(ValueError, match=r"notes.pt' is not a style model file .*torch could not read it"):
        StyleModel.load(tmp_path / "notes.pt")
    torch.save([1, 2], tmp_path / "list.pt")  # a torch file, but not a dict
    with pytest.raises(ValueError, match=r"not a style model file \(format 'list'"):
        StyleModel.load(tmp_path / "list.pt")


def test_min_purity_filters_shared_codes(style):
    _, _, d = style
    with pytest.raises(ValueError, match="lower min_purity"):
        export_style(d / "ck", str(d / "toy.npz"), d / "p.pt", min_purity=1.01)
    stats = export_style(d / "ck", str(d / "toy.npz"), d / "p.pt", min_purity=0.9)
    assert all(s["library_purity"] >= 0.9 for s in stats.values())


def test_motion_distance_is_zero_on_a_decoded_window_and_the_library_form_matches_it(style):
    m = style[0]
    G, M = m.library_motion.shape[:2]
    assert torch.isclose(m.feature_weight.sum(), torch.tensor(1.0))
    # each feature group weighs alike: a group's weights sum to 1 / n_groups whatever its width
    start = 0
    for d in m.feature_dims:
        assert torch.isclose(m.feature_weight[start : start + d].sum(), torch.tensor(1.0 / len(m.feature_dims)))
        start += d
    # a raw window that is exactly library code (1, 2)'s decoded motion is at distance 0 from it
    decoded = m.library_motion[1, 2]
    raw = decoded * m.std + m.mean
    assert float(m.motion_distance(raw[None], decoded[None])) < 1e-9
    torch.manual_seed(0)
    windows = torch.cat([raw[None], m.mean + m.std * torch.randn(5, m.T, m.D)])
    table = m.library_motion_distance(windows)  # (6, G, M)
    assert table.shape == (6, G, M) and float(table[0, 1, 2]) < 1e-4
    direct = torch.stack([torch.stack([m.motion_distance(windows, m.library_motion[g, j].expand_as(windows))
                                       for j in range(M)], -1) for g in range(G)], 1)
    assert torch.allclose(table, direct, rtol=1e-4, atol=1e-4)
    # one data standard deviation off in every feature is a distance of 1
    assert torch.isclose(m.motion_distance(raw[None] + m.std, decoded[None]), torch.tensor([1.0]), atol=1e-5)


def test_group_weight_scales_one_groups_part_of_the_motion_distance(style):
    m = style[0]
    contact = m.feature_slice("base_height")
    w = m.group_weight({"base_height": 3.0})
    assert torch.allclose(w[contact], 3.0 * m.feature_weight[contact])
    rest = torch.ones(m.D, dtype=torch.bool)
    rest[contact] = False
    assert torch.equal(w[rest], m.feature_weight[rest])
    # a window off the decoded motion only in that group: the distance is exactly three times as large
    decoded = m.library_motion[0, 1]
    raw = decoded * m.std + m.mean
    off = raw.clone()
    off[:, contact] += 0.5 * m.std[contact]
    plain = m.motion_distance(off[None], decoded[None])
    assert float(plain) > 0.01
    assert torch.isclose(m.motion_distance(off[None], decoded[None], w), 3.0 * plain, rtol=1e-5)
    torch.manual_seed(1)
    windows = m.mean + m.std * torch.randn(4, m.T, m.D)
    G, M = m.library_motion.shape[:2]
    table = m.library_motion_distance(windows, w)
    direct = torch.stack([torch.stack([m.motion_distance(windows, m.library_motion[g, j].expand_as(windows), w)
                                       for j in range(M)], -1) for g in range(G)], 1)
    assert torch.allclose(table, direct, rtol=1e-4, atol=1e-4)
    with pytest.raises(ValueError, match=r"unknown feature group\(s\) \['feet'\]"):
        m.group_weight({"feet": 2.0})
    with pytest.raises(ValueError, match="finite factors > 0"):
        m.group_weight({"base_height": 0.0})
