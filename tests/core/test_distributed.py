"""Data-parallel training on 2 CPU ranks (gloo): the gradient all-reduce keeps parameters identical."""

import subprocess
import sys
from pathlib import Path

import torch


def test_two_gloo_ranks_stay_identical(tmp_path):
    worker = Path(__file__).with_name("dist_worker.py")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_port=29533",
           str(worker), str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in (0, 1))
    assert r0["seed"] != r1["seed"]  # each rank rolls out differently ...
    assert not torch.equal(r0["obs"], r1["obs"])
    for key, value in r0["after"].items():  # ... yet the parameters agree after every update
        assert torch.equal(value, r1["after"][key]), key
    changed = [k for k, v in r0["after"].items() if not torch.equal(v, r0["before"][k])]
    assert changed, "training changed no parameter"
