"""Each model trains on a tiny synthetic set; Gumbel-softmax, VQ straight-through and dead-code restarts."""

import numpy as np
import pytest
import torch

from tools.latent.config import make_config
from tools.latent.models import VQVAE, CategoricalVAE, build_model, gumbel_softmax
from tools.latent.models.base import anneal
from tools.latent.train import train


@pytest.mark.parametrize("model", ["ae", "vae", "vqvae", "cvae_prior"])
def test_loss_falls(model, tiny, tmp_path):
    r = train({**tiny, "model": model, "data": "toy", "out": str(tmp_path), "steps": 60, "lr": 3e-3})
    rec = np.array([h["recon"] for h in r["history"]])
    tot = np.array([h["loss"] for h in r["history"]])
    assert np.all(np.isfinite(tot))
    assert rec[-10:].mean() < 0.8 * rec[:5].mean(), rec
    assert tot[-10:].mean() < tot[:5].mean()
    assert (tmp_path / "model.pt").exists() and (tmp_path / "normalization.json").exists()


def test_gumbel_softmax_low_temperature_is_one_hot():
    torch.manual_seed(0)
    logits = torch.randn(512, 4, 6)
    soft = gumbel_softmax(logits, tau=1e-3, hard=False)
    assert torch.allclose(soft.sum(-1), torch.ones(512, 4), atol=1e-5)
    assert (soft.max(-1).values > 0.999).float().mean() > 0.99
    warm = gumbel_softmax(logits, tau=5.0, hard=False)
    assert warm.max(-1).values.mean() < 0.6  # high temperature is far from one-hot
    hard = gumbel_softmax(logits.requires_grad_(), tau=0.5, hard=True)
    torch.testing.assert_close(hard.detach(), torch.nn.functional.one_hot(hard.argmax(-1), 6).float(), atol=1e-6, rtol=0)
    hard[..., 0].sum().backward()  # straight-through: gradient reaches the logits
    assert logits.grad.abs().sum() > 0


def test_cvae_inference_codes_are_one_hot_and_tau_anneals(tiny):
    cfg = make_config({**tiny, "model": "cvae_prior", "tau_start": 2.0, "tau_end": 0.1, "tau_anneal_steps": 100})
    m = build_model(cfg, 8, 5).eval()
    e = m.embed(torch.randn(32, 8, 5)).view(32, cfg["n_codes"], cfg["n_classes"])
    assert torch.equal(e.sum(-1), torch.ones(32, cfg["n_codes"])) and set(e.unique().tolist()) <= {0.0, 1.0}
    assert m.tau(0) == pytest.approx(2.0) and m.tau(100) == pytest.approx(0.1) and m.tau(500) == pytest.approx(0.1)
    assert 0.1 < m.tau(50) < 2.0
    assert anneal(5, 0.0, 1.0, 10) == pytest.approx(0.5)


def test_vq_straight_through_passes_gradients_to_encoder(tiny):
    torch.manual_seed(0)
    cfg = make_config({**tiny, "model": "vqvae"})
    m: VQVAE = build_model(cfg, 8, 5)
    x = torch.randn(16, 8, 5)
    z_e = m.encode(x).detach().requires_grad_()
    z_q, idx, e = m.quantize(z_e)
    # Forward value is the code, up to the float32 rounding of z_e + (e - z_e): an absolute tolerance, since
    # a relative one fails wherever a code entry is near zero.
    rounding = 4 * torch.finfo(z_e.dtype).eps * (z_e.detach().abs().max() + e.detach().abs().max())
    torch.testing.assert_close(z_q, e, rtol=0.0, atol=float(rounding))
    w = torch.randn_like(z_q)
    (z_q * w).sum().backward()
    assert torch.allclose(z_e.grad, w)  # identity gradient through the quantizer
    m.zero_grad()
    z_q, _, _ = m.quantize(m.encode(x))
    torch.nn.functional.mse_loss(m.decoder(z_q.flatten(1)), x).backward()  # reconstruction only
    g = sum(p.grad.abs().sum() for p in m.encoder.parameters())
    assert g > 0


def test_vq_dead_code_restart_revives_unused_code(tiny):
    torch.manual_seed(0)
    cfg = make_config({**tiny, "model": "vqvae", "n_embed": 8})
    m: VQVAE = build_model(cfg, 8, 5).train()
    with torch.no_grad():
        m.codebook.weight[3] = 1e4  # far from every encoder output: never chosen
    x = torch.randn(64, 8, 5)
    m.loss(x, 0)
    assert m.usage[3] == 0
    n = m.restart_dead_codes(m.encode(x).detach())
    assert n >= 1 and m.codebook.weight[3].abs().max() < 1e3
    assert torch.all(m.usage == 0)  # counts restart
    m.loss(x, 1)
    assert m.usage[3] > 0  # the revived code is used now
    # the training hook restarts on schedule
    assert "restarted" in m.on_step(cfg["restart_every"], x) and m.on_step(1, x) == {}


def test_vae_beta_anneals(tiny):
    cfg = make_config({**tiny, "model": "vae", "beta": 0.1, "beta_start": 0.0, "beta_anneal_steps": 10})
    m = build_model(cfg, 8, 5)
    assert m.beta(0) == 0.0 and m.beta(5) == pytest.approx(0.05) and m.beta(20) == pytest.approx(0.1)
    loss, logs = m.loss(torch.randn(4, 8, 5), 20)
    assert logs["kl"] >= 0 and torch.isfinite(loss)


def test_prior_takes_command(tiny):
    cfg = make_config({**tiny, "model": "cvae_prior"})
    m: CategoricalVAE = build_model(cfg, 8, 5, command_dim=3)
    loss, logs = m.loss(torch.randn(4, 8, 5), 0, torch.randn(4, 3))
    loss.backward()
    assert m.prior_net[0].weight.shape[1] == 5 + 3 and m.prior_net[0].weight.grad.abs().sum() > 0


@pytest.mark.parametrize("arch", ["mlp", "conv"])
@pytest.mark.parametrize("model", ["ae", "vae", "vqvae", "cvae_prior"])
def test_shapes(model, arch, tiny):
    cfg = make_config({**tiny, "model": model, "arch": arch})
    m = build_model(cfg, 9, 5)  # odd T exercises the strided conv
    x = torch.randn(3, 9, 5)
    assert m.reconstruct(x).shape == (3, 9, 5) and m.embed(x).shape[0] == 3
    loss, _ = m.loss(x, 0)
    loss.backward()
    codes = m.codes(x)
    assert codes is None or (codes.dtype == torch.long and codes.max() < m.n_choices)
