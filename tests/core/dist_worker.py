"""One torchrun rank of tests/core/test_distributed.py: trains, then dumps its parameters."""

import os
import sys

import torch

from legged_lab.runner import Runner, close_distributed, load_run_cfg, make_env


def main(out_dir: str) -> None:
    cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "distributed=true", "env.num_envs=2",
                        "agent.num_steps_per_env=4", "agent.max_iterations=2", "seed=3"])
    env = make_env(cfg)
    rank = int(os.environ["RANK"])
    runner = Runner(env, cfg.agent, None, "cpu", cfg.task, distributed=True)
    before = {k: v.clone() for k, v in runner.alg.get_policy().state_dict().items()}
    runner.learn(cfg.agent.max_iterations)
    after = runner.alg.get_policy().state_dict()
    torch.save({"rank": rank, "seed": env.seed, "before": before, "after": after,
                "obs": env.obs["policy"].clone()}, os.path.join(out_dir, f"rank{rank}.pt"))
    close_distributed()


if __name__ == "__main__":
    main(sys.argv[1])
