"""Data-parallel training on 2 CPU ranks (gloo): the gradient all-reduce keeps parameters identical."""

import json

import torch


def test_two_gloo_ranks_stay_identical(two_gloo_ranks):
    out = two_gloo_ranks("dist_worker.py", 29533)
    r0, r1 = (torch.load(out / f"rank{r}.pt", weights_only=False) for r in (0, 1))
    assert r0["seed"] != r1["seed"]  # each rank rolls out differently ...
    assert not torch.equal(r0["obs"], r1["obs"])
    for key, value in r0["after"].items():  # ... yet the parameters agree after every update
        assert torch.equal(value, r1["after"][key]), key
    changed = [k for k, v in r0["after"].items() if not torch.equal(v, r0["before"][k])]
    assert changed, "training changed no parameter"


def test_ranks_stop_together_at_a_time_limit_one_rank_reaches(two_gloo_ranks):
    # A rank that stopped alone would leave the other blocked in its next all-reduce: the timeout fails it.
    out = two_gloo_ranks("time_limit_worker.py", 29537, timeout_s=240.0)
    iterations = [json.loads((out / f"limit_rank{r}.json").read_text())["iterations"] for r in (0, 1)]
    assert iterations == [1, 1]
    # Only rank 0 saves, and only the checkpoint of the iteration it stopped at.
    assert sorted(p.name for p in out.glob("logs/velocity-go1/*/model_*.pt")) == ["model_0.pt"]
