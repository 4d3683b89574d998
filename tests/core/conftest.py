"""Helpers of the core tests."""

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.fixture
def two_gloo_ranks(tmp_path):
    """``run(worker, port, timeout_s)``: ``torchrun --nproc_per_node=2`` of the worker script next to these
    tests, with ``tmp_path`` as its one argument (where the ranks write); fails the test on a nonzero exit,
    or when the ranks have not finished after ``timeout_s`` (a rank blocked in a collective never does)."""

    def run(worker: str, port: int, timeout_s: float = 600.0) -> Path:
        cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", f"--master_port={port}",
               str(Path(__file__).with_name(worker)), str(tmp_path)]
        # Files, not pipes: a rank that outlives torchrun would hold a pipe open and block the read.
        log = tmp_path / f"{Path(worker).stem}.log"
        with open(log, "w") as out:
            proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, text=True)
            try:
                proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                # SIGTERM lets torchrun end its ranks (they run in sessions of their own); SIGKILL if it will not.
                proc.terminate()
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                pytest.fail(f"{worker}: the ranks had not finished after {timeout_s:g} s\n{log.read_text()[-3000:]}")
        assert proc.returncode == 0, log.read_text()[-6000:]
        return tmp_path

    return run
