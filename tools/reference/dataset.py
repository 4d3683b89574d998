"""Reference dataset: one .npz of per-control-step arrays plus a JSON metadata sidecar, and a
loader that serves random states and time windows on a torch device.

Files: ``PATH.npz`` (arrays, leading dimension T = control steps; fields and shapes in
``fields.FIELDS``, also written into the metadata) and ``PATH.json`` (robot, controller settings,
rates, gait, command ranges, fields, baseline report). ``PATH.npz`` is either a full dataset
(every field) or a compact copy of some fields (``compact``); ``load`` reads both. Windows never
cross an episode boundary (a fall and reset starts a new episode).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from . import compact
from .fields import FIELDS

FORMAT_VERSION = 1


def paths(path: str | Path) -> tuple[Path, Path]:
    """``PATH.npz`` and ``PATH.json`` of a dataset given with or without either suffix. Any other dot
    in the name stays (``go1_2.5s`` -> ``go1_2.5s.npz``, not ``go1_2.npz``, which another name could share)."""
    p = Path(path)
    if p.suffix in (".npz", ".json"):
        p = p.with_suffix("")
    return p.with_name(p.name + ".npz"), p.with_name(p.name + ".json")


def save(path: str | Path, log: dict[str, np.ndarray], metadata: dict, float_dtype: str = "float64") -> tuple[Path, Path]:
    """Write ``PATH.npz`` + ``PATH.json``. ``float_dtype="float32"`` halves the file (the loader
    serves float32 anyway); the default float64 keeps the bitwise replay of the logged torques."""
    if float_dtype not in ("float64", "float32"):
        raise ValueError(f"dataset.save: float_dtype must be 'float64' or 'float32', got {float_dtype!r}")
    log = {k: v.astype(float_dtype) if np.issubdtype(v.dtype, np.floating) else v for k, v in log.items()}
    npz, meta_path = paths(path)
    npz.parent.mkdir(parents=True, exist_ok=True)
    missing = set(FIELDS) - set(log)
    if missing:
        raise ValueError(f"dataset: log lacks fields {sorted(missing)}")
    np.savez_compressed(npz, **{k: log[k] for k in FIELDS})
    meta = dict(metadata)
    meta["format_version"] = FORMAT_VERSION
    meta["num_steps"] = int(len(log["time"]))
    meta["num_episodes"] = int(log["episode"][-1] + 1)
    meta["fields"] = {k: {"shape": ["T", *shape], "dtype": str(log[k].dtype), "meaning": doc} for k, (shape, doc) in FIELDS.items()}
    meta_path.write_text(json.dumps(meta, indent=2))
    return npz, meta_path


def load(path: str | Path, fields: list[str] | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays and metadata of a dataset (``fields``: the fields needed, default all; a compact
    copy gives back exactly what was written into it). A ``ValueError`` naming the file when either
    file is not what ``save`` or ``compact.save`` writes (not an .npz, not JSON, a needed field or the
    robot missing)."""
    npz, meta_path = paths(path)
    try:
        with np.load(npz, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
        if compact.is_compact(list(arrays)):
            arrays = compact.decode(arrays)
    except (ValueError, OSError, EOFError) as e:  # numpy's message for a non-zip file talks of pickles
        raise ValueError(f"{npz}: not a reference dataset's arrays (.npz of python -m tools.reference; "
                         f"{type(e).__name__})") from None
    missing = [k for k in (FIELDS if fields is None else fields) if k not in arrays]
    if missing:
        raise ValueError(f"{npz}: lacks the fields {missing}; not a dataset of python -m tools.reference"
                         + (" (or a compact copy without them)" if fields is not None else ""))
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{meta_path}: not valid JSON at line {e.lineno}: {e.msg}") from None
    if not isinstance(meta, dict) or "robot" not in meta:
        raise ValueError(f"{meta_path}: expected the metadata of python -m tools.reference (a mapping with 'robot')")
    return arrays, meta


class ReferenceDataset:
    """Arrays of a saved dataset as torch tensors on ``device`` (float32, bool and int64 kept)."""

    def __init__(self, path: str | Path, device: str | torch.device = "cpu", seed: int = 0):
        arrays, self.metadata = load(path)
        self.device = torch.device(device)
        self.data: dict[str, torch.Tensor] = {}
        for k, v in arrays.items():
            t = torch.from_numpy(v)
            if t.is_floating_point():
                t = t.float()
            self.data[k] = t.to(self.device)
        self.num_steps = int(self.data["time"].shape[0])
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        ep = self.data["episode"]
        # Index of the last step of each row's episode, to keep windows inside one episode.
        last = torch.zeros_like(ep)
        ends = torch.cat([torch.nonzero(ep[1:] != ep[:-1]).flatten(), torch.tensor([self.num_steps - 1], device=self.device)])
        starts = torch.cat([torch.tensor([0], device=self.device), ends[:-1] + 1])
        for s, e in zip(starts.tolist(), ends.tolist()):
            last[s : e + 1] = e
        self._episode_last = last

    def __len__(self) -> int:
        return self.num_steps

    def window_starts(self, length: int) -> torch.Tensor:
        """Start indices whose ``length`` steps stay inside one episode."""
        idx = torch.arange(self.num_steps, device=self.device)
        return idx[idx + length - 1 <= self._episode_last]

    def sample_states(self, n: int, fields: list[str] | None = None) -> dict[str, torch.Tensor]:
        """n random steps: dict of (n, ...) tensors."""
        idx = torch.randint(0, self.num_steps, (n,), device=self.device, generator=self.generator)
        return {k: v[idx] for k, v in self.data.items() if fields is None or k in fields}

    def sample_windows(self, n: int, length: int, fields: list[str] | None = None) -> dict[str, torch.Tensor]:
        """n random windows of ``length`` consecutive steps within one episode: dict of
        (n, length, ...) tensors."""
        starts = self.window_starts(length)
        if len(starts) == 0:
            raise ValueError(f"dataset: no episode is {length} steps long")
        pick = starts[torch.randint(0, len(starts), (n,), device=self.device, generator=self.generator)]
        idx = pick[:, None] + torch.arange(length, device=self.device)[None, :]
        return {k: v[idx] for k, v in self.data.items() if fields is None or k in fields}
