"""One torchrun rank of tests/core/test_distributed.py: trains under a time limit that only rank 0 reaches."""

import json
import os
import sys

from legged_lab.runner import close_distributed, load_run_cfg
from legged_lab.train import train


def main(out_dir: str) -> None:
    rank = int(os.environ["RANK"])
    # Rank 0 is out of time after its first iteration, rank 1 never: the ranks must still stop together.
    limit = 1e-6 if rank == 0 else 1e6
    cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "distributed=true", "env.num_envs=2",
                        "agent.num_steps_per_env=4", "agent.max_iterations=4", "seed=3", "eval_steps=0",
                        f"time_limit_s={limit}", f"log_root={out_dir}/logs", "run_name=limit"])
    summary = train(cfg)
    with open(os.path.join(out_dir, f"limit_rank{rank}.json"), "w") as f:
        json.dump({"iterations": summary["iterations"]}, f)
    close_distributed()


if __name__ == "__main__":
    main(sys.argv[1])
