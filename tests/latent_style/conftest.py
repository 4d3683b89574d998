"""A tiny style model trained on the committed MIMOC data, so the task tests do not depend on the
committed style model (and run in seconds)."""

from pathlib import Path

import pytest
import torch

from tasks.latent_style.command import DEFAULT_START_DATA
from tools.latent import CLASSIFIER_WINDOW, STYLE_FEATURES, GaitClassifier, contact_windows, export_style
from tools.latent.train import train

DATA = Path(DEFAULT_START_DATA)


@pytest.fixture(autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="session")
def style_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("style")
    train({"model": "cvae_prior", "data": str(DATA), "out": str(d / "ckpt"), "features": STYLE_FEATURES, "window": 24,
           "command_key": "command", "n_codes": 4, "n_classes": 8, "hidden": 32, "steps": 20, "progress": False,
           "threads": 1, "device": "cpu", "val_every": 1000})
    clf = GaitClassifier.fit(contact_windows(DATA, CLASSIFIER_WINDOW), 0.02)
    export_style(d / "ckpt", str(DATA), d / "style.pt", classifier=clf)
    return str(d / "style.pt")
