"""One torchrun rank of tests/core/test_distributed.py: resumes a 1-process checkpoint on 2 ranks."""

import os
import sys
from pathlib import Path

import torch

from legged_lab.runner import Runner, close_distributed, load_checkpoint, load_run_cfg, make_env


def main(out_dir: str) -> None:
    checkpoint = (Path(out_dir) / "resume_from.txt").read_text().strip()
    cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "distributed=true", "env.num_envs=2",
                        "agent.num_steps_per_env=4", "agent.max_iterations=1", "seed=5", f"resume={checkpoint}"])
    env = make_env(cfg)
    rank = int(os.environ["RANK"])
    runner = Runner(env, cfg.agent, None, "cpu", cfg.task, distributed=True)
    load_checkpoint(runner, checkpoint, "cpu", "resume")
    loaded = {k: v.clone() for k, v in runner.alg.get_policy().state_dict().items()}
    start = runner.current_learning_iteration
    runner.learn(cfg.agent.max_iterations)
    after = runner.alg.get_policy().state_dict()
    torch.save({"start": start, "loaded": loaded, "after": after}, os.path.join(out_dir, f"resumed_rank{rank}.pt"))
    if rank == 0:
        runner.save(os.path.join(out_dir, "two_rank_model.pt"))
    close_distributed()


if __name__ == "__main__":
    main(sys.argv[1])
