"""The adversarial motion prior: it learns to tell data from policy snippets, its buffer is a ring with
validity, and its state round-trips."""

import pytest
import torch

from legged_lab.mdp.motion_prior import MotionPrior, MotionPriorCfg


def _prior(data, num_envs=64, std=1.0, **cfg):
    d = data.shape[-1]
    current = lambda: (torch.zeros(num_envs, data.shape[1], d), torch.ones(num_envs, dtype=torch.bool))  # noqa: E731
    cfg = MotionPriorCfg(**{"hidden": (32, 32), "learning_rate": 3e-3, "batch_size": 256, "buffer_steps": 4, **cfg})
    return MotionPrior(cfg, data, torch.zeros(d), torch.full((d,), std), num_envs, "cpu", current, seed=0)


def _sine_snippets(n, phase_step=0.3, seed=0):
    """(n, 2, 2) transitions of a unit circle at a fixed angular step: the 'data' motion."""
    g = torch.Generator().manual_seed(seed)
    a = torch.rand(n, generator=g) * 6.283
    pts = lambda t: torch.stack([t.cos(), t.sin()], -1)  # noqa: E731
    return torch.stack([pts(a), pts(a + phase_step)], 1)


def test_discriminator_learns_to_pay_data_motion_over_other_motion():
    torch.manual_seed(0)
    data = _sine_snippets(2048)
    # Normalized units (std 0.1): the two motions' second frames lie ~6 std apart, like gaits' features.
    prior = _prior(data, updates_per_iteration=20, std=0.1)
    # The "policy" moves on the same circle but backwards: the same states, other transitions,
    # so only the transition (not a single frame) tells it from data.
    policy = _sine_snippets(64 * 4, phase_step=-0.3, seed=1).view(4, 64, 2, 2)
    before = (prior.reward(data[:256]).mean() - prior.reward(policy[0]).mean()).item()
    for _ in range(15):
        for step in range(4):
            prior.record(policy[step], torch.ones(64, dtype=torch.bool))
        stats = prior.update()
    assert set(stats) == {"loss", "gradient_penalty", "d_data", "d_policy"}
    assert stats["d_data"] > 0.5 and stats["d_policy"] < -0.5
    r_data, r_policy = prior.reward(_sine_snippets(256, seed=2)).mean(), prior.reward(policy[0]).mean()
    assert 0 <= r_policy < 0.5 < 0.8 < r_data <= 1
    assert abs(before) < 0.2  # untrained: no preference


def test_buffer_is_a_ring_and_only_valid_snippets_train():
    data = _sine_snippets(64)
    prior = _prior(data, num_envs=3, buffer_steps=2)
    for k in range(3):
        prior.record(torch.full((3, 2, 2), float(k)), torch.tensor([True, k != 2, False]))
    # rows: step 2 overwrote row 0; step 1 stays in row 1
    assert prior.pointer.item() == 1
    assert torch.equal(prior.buffer[0, :, 0], torch.full((3,), 2.0))
    assert torch.equal(prior.buffer[1, :, 0], torch.full((3,), 1.0))
    assert prior.buffer_valid.tolist() == [[True, False, False], [True, True, False]]
    assert prior.buffer[prior.buffer_valid].shape == (3, 4)
    empty = _prior(data, num_envs=3)
    empty.record(torch.zeros(3, 2, 2), torch.zeros(3, dtype=torch.bool))
    assert empty.update() == {}  # nothing valid: no step on an empty pool


def test_state_round_trip_and_errors():
    data = _sine_snippets(128)
    a, b = _prior(data), _prior(data)
    b.net[0].weight.data.add_(1.0)
    a.record(_sine_snippets(64, seed=3), torch.ones(64, dtype=torch.bool))
    a.update()
    b.load_state_dict(a.state_dict())
    x = _sine_snippets(8, seed=4)
    assert torch.equal(a.score(x), b.score(x))
    with pytest.raises(ValueError, match="frames=3"):
        _prior(data, frames=3)
    with pytest.raises(ValueError, match="at least 2"):
        _prior(data[:1])


def test_two_gloo_ranks_keep_one_discriminator(two_gloo_ranks):
    out = two_gloo_ranks("motion_prior_worker.py", 29541)
    r0, r1 = (torch.load(out / f"prior_rank{r}.pt", weights_only=False) for r in (0, 1))
    assert r0["stats"]["d_policy"] != r1["stats"]["d_policy"]  # the ranks trained on different snippets
    assert not torch.equal(r0["before"][0], r1["before"][0])  # seeded apart ...
    for a, b in zip(r0["after"], r1["after"]):
        assert torch.equal(a, b)  # ... one discriminator after the update
    assert any(not torch.equal(a, s) for a, s in zip(r0["after"], r0["before"]))


def test_initial_weights_follow_the_seed_and_leave_the_global_stream_alone():
    data = _sine_snippets(64)
    torch.manual_seed(5)
    expected = torch.rand(3)
    torch.manual_seed(5)
    a = _prior(data)
    assert torch.equal(torch.rand(3), expected)
    torch.randn(10)
    b = _prior(data)
    assert all(torch.equal(x, y) for x, y in zip(a.net.parameters(), b.net.parameters()))
