"""Data-parallel training on 2 CPU ranks (gloo): the gradient all-reduce keeps parameters identical."""

import json

import torch

from legged_lab.train import main as train_main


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


def test_resume_on_more_ranks_then_on_fewer(two_gloo_ranks, tmp_path):
    one = tmp_path / "one"
    assert train_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=2",
                       "agent.num_steps_per_env=4", "agent.save_interval=1", f"log_root={one}", "eval_steps=0",
                       "seed=1"]) == 0
    checkpoint = next(one.glob("velocity-go1/*/model_1.pt"))
    saved = torch.load(checkpoint, weights_only=False)
    (tmp_path / "resume_from.txt").write_text(str(checkpoint))

    out = two_gloo_ranks("resume_worker.py", 29539)
    r0, r1 = (torch.load(out / f"resumed_rank{r}.pt", weights_only=False) for r in (0, 1))
    for rank in (r0, r1):  # both ranks continue the 1-process run: its iteration and its weights
        assert rank["start"] == saved["iter"] == 1
        for key, value in saved["actor_state_dict"].items():
            assert torch.equal(rank["loaded"][key], value), key
    for key, value in r0["after"].items():
        assert torch.equal(value, r1["after"][key]), key
    assert any(not torch.equal(v, r0["loaded"][k]) for k, v in r0["after"].items()), "resuming trained nothing"

    # ... and the 2-rank checkpoint resumes in one process.
    assert train_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=1",
                       "agent.num_steps_per_env=4", f"log_root={tmp_path / 'back'}", "eval_steps=0", "seed=1",
                       f"resume={out / 'two_rank_model.pt'}"]) == 0
    # rsl-rl counts on from the loaded iteration (see test_train_then_resume): 1 iteration has its number.
    two_rank = torch.load(out / "two_rank_model.pt", weights_only=False)
    final = [torch.load(c, weights_only=False) for c in (tmp_path / "back").glob("velocity-go1/*/model_*.pt")]
    assert [c["iter"] for c in final] == [two_rank["iter"]]
    key = next(k for k in two_rank["actor_state_dict"] if k.endswith("weight"))
    assert not torch.equal(final[0]["actor_state_dict"][key], two_rank["actor_state_dict"][key])
