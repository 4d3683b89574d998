import pytest
import torch


@pytest.fixture(scope="session", autouse=True)
def _no_grad():
    torch.set_grad_enabled(False)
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
