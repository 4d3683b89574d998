"""One torchrun rank of tests/core/test_motion_prior.py: trains a motion prior on its own snippets."""

import os
import sys

import torch

from legged_lab.mdp.motion_prior import MotionPrior, MotionPriorCfg
from legged_lab.runner import close_distributed


def main(out_dir: str) -> None:
    torch.distributed.init_process_group("gloo")
    rank = int(os.environ["RANK"])
    data = torch.randn(256, 2, 3, generator=torch.Generator().manual_seed(0))
    current = lambda: (torch.zeros(8, 2, 3), torch.ones(8, dtype=torch.bool))  # noqa: E731
    cfg = MotionPriorCfg(hidden=(16,), batch_size=32, buffer_steps=2, updates_per_iteration=3)
    # Seeded apart, as the ranks' envs are: the first update starts both from rank 0's weights.
    prior = MotionPrior(cfg, data, torch.zeros(3), torch.ones(3), 8, "cpu", current, seed=rank)
    before = [p.detach().clone() for p in prior.net.parameters()]
    # Each rank sees other policy motion; only the averaged gradients keep the discriminators equal.
    policy = torch.randn(2, 8, 2, 3, generator=torch.Generator().manual_seed(100 + rank)) + 2.0 * rank
    for step in range(2):
        prior.record(policy[step], torch.ones(8, dtype=torch.bool))
    stats = prior.update()
    torch.save({"before": before, "after": [p.detach().clone() for p in prior.net.parameters()], "stats": stats},
               os.path.join(out_dir, f"prior_rank{rank}.pt"))
    close_distributed()


if __name__ == "__main__":
    main(sys.argv[1])
