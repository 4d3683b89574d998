"""Evaluation on the synthetic toy set gives finite metrics and plots; the CLI trains 2 steps and evaluates."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from tools.latent.evaluate import evaluate
from tools.latent.metrics import ari, nmi, perplexity
from tools.latent.train import train

ROOT = Path(__file__).resolve().parents[2]


def _finite(m):
    return all(math.isfinite(v) for v in m.values() if isinstance(v, (int, float)))


@pytest.mark.parametrize("model", ["cvae_prior", "vqvae"])
def test_eval_on_toy_is_finite(model, tiny, tmp_path):
    train({**tiny, "model": model, "data": "toy", "out": str(tmp_path / "ck"), "steps": 25})
    m = evaluate(tmp_path / "ck", data="toy:7", overrides={"threads": 1, "device": "cpu"})
    assert _finite(m)
    common = ["recon_mse", "recon_rmse_raw/joint_pos", "perplexity", "dead_codes", "nmi", "ari", "nmi_codes"]
    planner = ["prior_agreement", "prior_code_mse", "plan_err_best_of_k", "plan_err_single", "plan_err_oracle",
               "ood_rate_best_of_k", "ood_rate_single", "distinct_codes", "plan_spread"]
    for k in common + (planner if model == "cvae_prior" else []):
        assert k in m, k
    if model == "cvae_prior":
        assert m["plan_err_oracle"] <= m["plan_err_best_of_k"] + 1e-6
        assert 0 <= m["ood_rate_best_of_k"] <= 1 and 1 <= m["distinct_codes"] <= tiny["K"]
        assert (tmp_path / "ck/eval/decoded_plans.png").exists()
    assert (tmp_path / "ck/eval/latent_clusters.png").exists()
    assert json.loads((tmp_path / "ck/eval/metrics.json").read_text())["recon_mse"] == m["recon_mse"]


def test_cluster_metrics():
    lab = np.repeat([0, 1, 2], 100)
    assert nmi(lab, lab) == pytest.approx(1.0) and ari(lab, (lab + 1) % 3) == pytest.approx(1.0)
    rnd = np.random.default_rng(0).integers(0, 3, 300)
    assert nmi(lab, rnd) < 0.05 and abs(ari(lab, rnd)) < 0.05
    assert perplexity(np.arange(8).repeat(5), 10) == (pytest.approx(8.0), 2)


def test_cli_train_two_steps_and_eval(tmp_path, capsys):
    data = tmp_path / "toy.npz"
    run = lambda *a: subprocess.run([sys.executable, "-m", "tools.latent", *a], cwd=ROOT, capture_output=True,
                                    text=True, timeout=120)
    r = run("toy", f"out={data}", "episodes=6", "len=100")
    assert r.returncode == 0, r.stderr
    ck = tmp_path / "ck"
    r = run("train", "model=cvae_prior", f"data={data}", f"out={ck}", "steps=2", "hidden=32", "window=8",
            "batch_size=16", "threads=1", "device=cpu", "command_key=command")
    assert r.returncode == 0, r.stderr
    assert {"model.pt", "config.json", "normalization.json", "history.json", "tb"} <= {p.name for p in ck.iterdir()}
    assert any((ck / "tb").iterdir())
    r = run("eval", f"ckpt={ck}", f"data={data}", "K=4", "plan_states=32", "threads=1", "device=cpu")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert _finite(m) and "plan_err_best_of_k" in m
    assert run("train", "model=nope", "data=toy").returncode == 2

    # A second training into the same folder stops before it touches the first model, unless overwrite=1.
    from tools.latent.__main__ import main

    saved = (ck / "model.pt").read_bytes()
    args = ["train", "model=cvae_prior", f"data={data}", f"out={ck}", "steps=1", "hidden=32", "window=8",
            "batch_size=16", "threads=1", "device=cpu", "command_key=command", "progress=0"]
    assert main(args) == 2
    assert (ck / "model.pt").read_bytes() == saved
    assert main([*args, "overwrite=1"]) == 0
    assert (ck / "model.pt").read_bytes() != saved
    assert main(["eval", f"ckpt={tmp_path / 'none'}", f"data={data}"]) == 2
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "model.pt").write_text("not a model")
    capsys.readouterr()
    assert main(["eval", f"ckpt={tmp_path / 'junk'}", f"data={data}"]) == 2
    assert "ckpt: " in capsys.readouterr().err  # one line, not the unpickler's traceback
    torch.save({"weights": torch.zeros(2)}, tmp_path / "junk" / "model.pt")
    assert main(["eval", f"ckpt={tmp_path / 'junk'}", f"data={data}"]) == 2
    assert "missing ['config'" in capsys.readouterr().err


def test_toy_bench_summary(tiny, tmp_path):
    from tools.latent.toy_bench import run

    rows = run(out=tmp_path, models=("ae", "cvae_prior"), log=lambda m: None, **{**tiny, "steps": 3})
    assert set(rows) == {"ae", "cvae_prior"} and _finite(rows["cvae_prior"])
    assert (tmp_path / "summary.md").read_text().startswith("SYNTHETIC")


def test_purity_and_linear_probe():
    from tools.latent.metrics import linear_probe_accuracy, purity

    labels = np.array([0, 0, 0, 1, 1, 1])
    assert purity(labels, np.array([0, 0, 1, 2, 2, 3])) == 1.0  # finer clusters, each pure
    assert purity(labels, np.zeros(6, int)) == 0.5
    g = torch.Generator().manual_seed(0)
    y = torch.randint(3, (300,), generator=g)
    x = torch.randn(300, 5, generator=g) * 0.3 + torch.nn.functional.one_hot(y, 5).float() * 2.0
    assert linear_probe_accuracy(x[:200], y[:200].numpy(), x[200:], y[200:].numpy()) > 0.95
    noise = torch.randn(300, 5, generator=g)
    assert linear_probe_accuracy(noise[:200], y[:200].numpy(), noise[200:], y[200:].numpy()) < 0.6
