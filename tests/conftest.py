"""Suite-wide settings: headless rendering, torch threads shared out among xdist workers, every test
seeded, CUDA-only tests skipped on CPU machines."""

import os
import random

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

# Under pytest-xdist every worker would otherwise start one torch thread per core (N workers x N
# threads on a large machine). At least two each: on 2 cores the suite runs slower with one thread
# per worker than with two.
_workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
if _workers > 1:
    torch.set_num_threads(max(2, (os.cpu_count() or 1) // _workers))


@pytest.fixture(autouse=True)
def _seeded():
    """The global generators start every test from the same state. Without this a test that draws
    from them sees whatever the tests before it on its xdist worker left, so it passes or fails
    by the order the workers happened to take."""
    random.seed(0)
    np.random.seed(0)
    torch.manual_seed(0)


def pytest_collection_modifyitems(config, items):
    if torch.cuda.is_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA GPU")
    for item in items:
        if "cuda" in item.keywords:
            item.add_marker(skip)
