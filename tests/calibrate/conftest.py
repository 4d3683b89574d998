import pytest
import torch


@pytest.fixture(autouse=True)
def _no_grad():
    """The calibrator's replays need no autograd; restored after each test so that other test
    folders (training, latent models) are not affected."""
    with torch.no_grad():
        yield


@pytest.fixture(scope="session")
def synth_case(tmp_path_factory):
    """generate(name, duration) -> {"fit", "holdout", "truth"}; cached per session."""
    from tools.calibrate.synth.cases import get_case
    from tools.calibrate.synth.generate import generate_case

    root = tmp_path_factory.mktemp("synth")
    cache = {}

    def make(name, duration=10.0):
        key = (name, duration)
        if key not in cache:
            cache[key] = generate_case(get_case(name), root / f"{name}_{duration:g}", duration_s=duration)
        return cache[key]

    return make
