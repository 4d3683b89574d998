"""Command delay in whole physics steps: a ring buffer read at a per-world lag.

The buffer index lives on the device, so pushing and reading are capturable in a CUDA graph
(no Python integer changes between replays).
"""

from __future__ import annotations

import torch


class DelayBuffer:
    """Holds the last ``max_delay + 1`` values of a (num_worlds, dim) signal.

    ``push(x)`` then ``read()`` gives, for world w, the value pushed ``delay[w]`` pushes ago
    (``delay = 0`` returns ``x`` itself). Worlds reset with ``reset(mask, x)`` see ``x`` for
    every lag, as a driver that holds its first command would.
    """

    def __init__(self, num_worlds: int, dim: int, max_delay: int, device: torch.device | str,
                 dtype: torch.dtype | None = None):
        if max_delay < 0:
            raise ValueError(f"max_delay: expected >= 0 physics steps, got {max_delay}")
        self.length = max_delay + 1
        self.buffer = torch.zeros(self.length, num_worlds, dim, device=device, dtype=dtype)
        self.head = torch.zeros((), dtype=torch.long, device=device)
        self.delay = torch.zeros(num_worlds, dtype=torch.long, device=device)
        self._worlds = torch.arange(num_worlds, device=device)
        self.channel_delay: torch.Tensor | None = None
        """Optional per-world, per-channel lag (num_worlds, dim); overrides ``delay`` when set."""

    def set_delay(self, delay: torch.Tensor | int) -> None:
        """Per-world lag in physics steps, (num_worlds,) or a scalar, clipped to ``max_delay``."""
        self.delay.copy_(torch.as_tensor(delay, device=self.delay.device).clamp(0, self.length - 1))

    def set_channel_delay(self, delay: torch.Tensor) -> None:
        """Per-world, per-channel lag in physics steps, (num_worlds, dim), clipped to ``max_delay``
        (e.g. one joint's driver lagging more than the others)."""
        delay = torch.as_tensor(delay, device=self.delay.device).long().clamp(0, self.length - 1)
        if self.channel_delay is None or self.channel_delay.shape != delay.shape:
            self.channel_delay = delay.clone()
        else:
            self.channel_delay.copy_(delay)

    def push(self, x: torch.Tensor) -> None:
        self.head.add_(1).remainder_(self.length)
        self.buffer.index_copy_(0, self.head.view(1), x.unsqueeze(0))

    def read(self) -> torch.Tensor:
        """(num_worlds, dim) delayed values."""
        if self.channel_delay is not None:
            slot = (self.head - self.channel_delay).remainder(self.length)
            return self.buffer.gather(0, slot.unsqueeze(0)).squeeze(0)
        slot = (self.head - self.delay).remainder(self.length)
        return self.buffer[slot, self._worlds]

    def reset(self, mask: torch.Tensor, x: torch.Tensor) -> None:
        """Fill the history of the worlds in ``mask`` (num_worlds,) bool with ``x`` (num_worlds, dim)."""
        keep = (~mask).view(1, -1, 1).to(self.buffer.dtype)
        self.buffer.mul_(keep).add_((1.0 - keep) * x.unsqueeze(0))
