"""torchrun ranks: which one this process is, and leaving the process group cleanly."""

from __future__ import annotations

import os

import torch


def distributed_rank() -> tuple[int, int]:
    """(global rank, world size) from torchrun's environment; (0, 1) outside torchrun."""
    return int(os.getenv("RANK", "0")), int(os.getenv("WORLD_SIZE", "1"))


def close_distributed() -> None:
    """Leave the torchrun process group, if one is open, once every rank has reached this point.

    Without the barrier a rank that finishes first tears its connections down while a peer still
    talks to it, and gloo can abort the peer at exit (SIGABRT) although training succeeded."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        if torch.distributed.get_backend() == "nccl":
            # NCCL otherwise guesses the barrier's GPU; make_env pinned this rank to its own.
            torch.distributed.barrier(device_ids=[torch.cuda.current_device()])
        else:
            torch.distributed.barrier()
        torch.distributed.destroy_process_group()
