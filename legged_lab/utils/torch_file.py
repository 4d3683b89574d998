"""Reading a file that should hold a ``torch.save`` object, with an error a user can act on, and
writing one so that it is whole or absent."""

from __future__ import annotations

import contextlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

import torch

READ_ERRORS = (RuntimeError, KeyError, EOFError, OSError, pickle.UnpicklingError, ValueError)
"""What ``torch.load`` raises on a file that is not one of its own (truncated, text, another format)."""


def first_line(error: BaseException) -> str:
    """The first line of an exception's message (torch's run on over many), or its type's name."""
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def load_torch_file(path: str | os.PathLike, expected: str, key: str = "", error: type[ValueError] = ValueError,
                    map_location: str | torch.device = "cpu") -> Any:
    """``torch.load(path)``, or ``error`` saying that ``path`` (the value of ``key``, when given) is
    not ``expected``, with the unpickler's own first line, instead of its traceback."""
    try:
        return torch.load(path, map_location=map_location, weights_only=False)
    except READ_ERRORS as e:
        raise error(f"{key + ': ' if key else ''}{str(path)!r} is not {expected} (torch could not read it: "
                    f"{type(e).__name__}: {first_line(e)})") from None


def save_torch_file(obj: Any, path: str | os.PathLike) -> None:
    """``torch.save(obj, path)`` through a hidden file beside ``path`` renamed onto it, so that a save
    killed midway leaves ``path`` as it was (absent, or the previous file) and never a truncated one."""
    path = Path(path)
    handle, partial = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(handle)
    try:
        torch.save(obj, partial)
        with open(partial, "rb+") as f:
            os.fsync(f.fileno())  # on disk before the rename makes it the checkpoint
        os.replace(partial, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(partial)
        raise
