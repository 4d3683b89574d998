"""Helpers of the core tests."""

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.fixture
def two_gloo_ranks(tmp_path):
    """``run(worker, port)``: ``torchrun --nproc_per_node=2`` of the worker script next to these tests,
    with ``tmp_path`` as its one argument (where the ranks write); fails the test on a nonzero exit."""

    def run(worker: str, port: int) -> Path:
        cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", f"--master_port={port}",
               str(Path(__file__).with_name(worker)), str(tmp_path)]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
        return tmp_path

    return run
