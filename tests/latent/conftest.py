"""Latent-model tests: one torch thread (the tiny models are slower with more on a busy 2-core CPU)."""

import pytest
import torch

from tools.latent import toy


@pytest.fixture(autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


TINY = dict(hidden=48, layers=2, window=8, batch_size=64, progress=False, toy_episodes=9, toy_len=120,
            log_every=1, val_every=1000, n_embed=16, code_dim=8, n_codes=3, n_classes=6, latent_dim=8, threads=1,
            device="cpu", K=8, plan_states=64, eval_windows=600)


@pytest.fixture(scope="session")
def toy_arrays():
    return toy.generate(n_episodes=9, episode_len=120, seed=0)


@pytest.fixture
def tiny():
    return dict(TINY)
