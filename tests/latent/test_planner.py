"""The planner returns the best of K prior samples, in one batched prior and decoder pass."""

import torch

from tools.latent.config import make_config
from tools.latent.models import build_model
from tools.latent.planner import plan


def _model(tiny, command_dim=0):
    torch.manual_seed(0)
    return build_model(make_config({**tiny, "model": "cvae_prior"}), 8, 5, command_dim).eval()


def test_planner_returns_argmin_of_k(tiny):
    m = _model(tiny)
    m0 = torch.randn(6, 5)
    out = plan(m, m0, K=12, gen=torch.Generator().manual_seed(0))
    cand = out["candidates"]
    assert cand.shape == (6, 12, 8, 5) and out["plan"].shape == (6, 8, 5) and out["codes"].shape == (6, 12, 3)
    err = (cand[:, :, 0] - m0[:, None]).pow(2).mean(-1)
    torch.testing.assert_close(out["start_err"], err)
    assert torch.equal(out["choice"], err.argmin(1))
    for b in range(6):
        assert torch.equal(out["plan"][b], cand[b, err[b].argmin()])
        assert err[b, out["choice"][b]] <= err[b].min()
    # candidates are the decoded prior codes
    codes = torch.nn.functional.one_hot(out["codes"].flatten(0, 1), 6).float()
    torch.testing.assert_close(m.decode(codes).view_as(cand), cand)


def test_planner_is_one_batched_forward(tiny):
    m = _model(tiny, command_dim=3)
    calls = {"prior": [], "decoder": []}
    m.prior_net.register_forward_hook(lambda mod, i, o: calls["prior"].append(i[0].shape[0]))
    m.decoder.register_forward_hook(lambda mod, i, o: calls["decoder"].append(i[0].shape[0]))
    plan(m, torch.randn(4, 5), torch.randn(4, 3), K=32)
    assert calls == {"prior": [4 * 32], "decoder": [4 * 32]}


def test_best_of_k_start_error_not_worse_than_any_candidate(tiny):
    m = _model(tiny)
    m0 = torch.randn(50, 5)
    out = plan(m, m0, K=16, gen=torch.Generator().manual_seed(1))
    chosen = out["start_err"].gather(1, out["choice"][:, None]).squeeze(1)
    assert torch.all(chosen <= out["start_err"].mean(1))
    assert torch.all(chosen == out["start_err"].min(1).values)
