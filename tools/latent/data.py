"""Motion-window datasets: windows ``m_{0:T}`` of configured per-step features, never crossing episodes.

Input format (one or more ``.npz`` or ``.pt`` files, or folders of them): a dict of named per-step arrays,
all with the same leading length N (e.g. the MIMOC reference datasets of ``tools/reference``:
``joint_pos (N,12)``, ``joint_vel``, ``base_lin_vel_b (N,3)``, ``base_pos (N,3)``, ``foot_pos (N,4,3)``,
``phase``, ``command``, ``gait``). Episode boundaries come from the first of these keys that is present:
``episode_starts`` (E,) start indices, ``episode_lengths`` (E,), ``episode_id`` / ``episode`` (N,) ids,
``done`` (N,) true on each episode's last step; otherwise the whole file is one episode.

Per-step labels (``label_key``, default ``gait``) are optional and are used only by evaluation, never by
training. They may be per-step ints (named through ``<label_key>_names`` if present), per-step strings,
or one scalar for the whole file (file-level metadata, also read from a JSON string under ``metadata``).

Features: a list of names; each per-step array is flattened to ``(N, d)`` and concatenated in order.
Derived names: ``base_height`` (``base_pos[:, 2]``), ``base_lin_vel`` (alias of ``base_lin_vel_b``).
``default`` expands to those of ``DEFAULT_FEATURES`` that the data holds.

Tensors: a window batch is ``(batch, T, feature_dim)``, normalized per feature dimension with the
training set's mean/std (``Normalizer``, saved as ``normalization.json`` beside the model).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from legged_lab.utils.torch_file import load_torch_file

DEFAULT_FEATURES = ("joint_pos", "joint_vel", "base_lin_vel_b", "base_height", "foot_pos")
DERIVED = {
    "base_height": ("base_pos", lambda a: a[:, 2:3]),
    "base_lin_vel": ("base_lin_vel_b", lambda a: a),
}
EPISODE_KEYS = ("episode_starts", "episode_lengths", "episode_id", "episode", "done")


class DataError(ValueError):
    pass


@dataclass
class Episodes:
    """Raw (unnormalized) per-episode feature arrays, optional labels and commands."""

    feats: list[np.ndarray]  # each (L_e, D) float32
    labels: list[np.ndarray] | None  # each (L_e,) int64, -1 = unknown
    commands: list[np.ndarray] | None  # each (L_e, C) float32
    feature_names: list[str]
    feature_dims: list[int]
    label_names: list[str] = field(default_factory=list)

    def __len__(self):
        return len(self.feats)

    def subset(self, idx) -> Episodes:
        pick = lambda lst: None if lst is None else [lst[i] for i in idx]
        return Episodes(pick(self.feats), pick(self.labels), pick(self.commands), self.feature_names,
                        self.feature_dims, self.label_names)

    def split(self, val_frac: float, seed: int = 0) -> tuple[Episodes, Episodes]:
        """Split by whole episodes (a random ``val_frac`` of them, at least one when there are two)."""
        n = len(self)
        n_val = int(round(val_frac * n))
        if val_frac > 0 and n >= 2:
            n_val = min(max(n_val, 1), n - 1)
        perm = np.random.default_rng(seed).permutation(n)
        return self.subset(sorted(perm[n_val:])), self.subset(sorted(perm[:n_val]))


def _expand_paths(paths) -> list[Path]:
    if isinstance(paths, (str, Path)):
        paths = [p for p in str(paths).split(",") if p]
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            out += sorted(q for q in p.rglob("*") if q.suffix in (".npz", ".pt"))
        elif p.exists():
            out.append(p)
        else:
            raise DataError(f"data: {p} does not exist")
    if not out:
        raise DataError(f"data: no .npz/.pt files in {paths}")
    return out


def load_arrays(path) -> dict[str, np.ndarray]:
    path = Path(path)
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (ValueError, OSError, EOFError) as e:  # numpy's message for a non-zip file talks of pickles
            raise DataError(f"{path}: not an .npz of arrays ({type(e).__name__})") from None
    if path.suffix == ".pt":
        d = load_torch_file(path, "a dict of arrays (.pt)", error=DataError)
        if not isinstance(d, dict):
            raise DataError(f"{path}: expected a dict of arrays")
        return {k: (v.numpy() if torch.is_tensor(v) else np.asarray(v)) for k, v in d.items()}
    raise DataError(f"{path}: unsupported file type (use .npz or .pt)")


def _episode_bounds(d: dict, n: int, name: str) -> list[tuple[int, int]]:
    if "episode_starts" in d:
        starts = np.asarray(d["episode_starts"], np.int64).ravel()
    elif "episode_lengths" in d:
        starts = np.concatenate([[0], np.cumsum(np.asarray(d["episode_lengths"], np.int64).ravel())[:-1]])
    elif "episode_id" in d or "episode" in d:
        ids = np.asarray(d.get("episode_id", d.get("episode"))).ravel()
        starts = np.concatenate([[0], np.flatnonzero(ids[1:] != ids[:-1]) + 1])
    elif "done" in d:
        done = np.asarray(d["done"]).ravel().astype(bool)
        starts = np.concatenate([[0], np.flatnonzero(done[:-1]) + 1])
    else:
        starts = np.array([0])
    starts = np.unique(starts)
    if starts[0] != 0 or starts[-1] >= n:
        raise DataError(f"{name}: episode starts {starts[:5]}... outside [0, {n})")
    ends = np.append(starts[1:], n)
    return list(zip(starts.tolist(), ends.tolist()))


def _feature(d: dict, name: str, src: str) -> np.ndarray:
    if name in d:
        a = d[name]
    elif name in DERIVED and DERIVED[name][0] in d:
        a = DERIVED[name][1](np.asarray(d[DERIVED[name][0]]))
    else:
        avail = sorted(k for k, v in d.items() if np.ndim(v) >= 1)
        raise DataError(f"{src}: feature {name!r} not found; available: {avail} (+ derived {sorted(DERIVED)})")
    a = np.asarray(a, np.float32)
    return a.reshape(a.shape[0], -1)


def resolve_features(features, d: dict) -> list[str]:
    if isinstance(features, str):
        features = [f for f in features.split(",") if f]
    out = []
    for f in features:
        if f == "default":
            out += [g for g in DEFAULT_FEATURES if g in d or (g in DERIVED and DERIVED[g][0] in d)]
        else:
            out.append(f)
    if not out:
        raise DataError(f"features: none of {features} present")
    return list(dict.fromkeys(out))


def _file_labels(d: dict, label_key: str, n: int):
    """(per-step label values as strings or ints, names-or-None) or None."""
    val = d.get(label_key)
    if val is None and "metadata" in d:
        try:
            meta = json.loads(str(np.asarray(d["metadata"]).item()))
            val = meta.get(label_key)
        except (ValueError, AttributeError):
            val = None
    if val is None:
        return None
    val = np.asarray(val)
    if val.ndim == 0 or val.size == 1:
        val = np.full(n, val.ravel()[0])
    if val.shape[0] != n:
        raise DataError(f"labels {label_key!r}: length {val.shape[0]} != {n} steps")
    names = d.get(f"{label_key}_names")
    if names is not None and np.issubdtype(val.dtype, np.integer):
        names = [str(s) for s in np.asarray(names).ravel()]
        val = np.array([names[i] if i >= 0 else "" for i in val])
    return val.astype(str)


def load_episodes(paths, features="default", label_key: str | None = "gait", command_key: str | None = None,
                  arrays: list[dict] | None = None) -> Episodes:
    """Load and featurize episodes from files (or from in-memory ``arrays`` dicts, one per source)."""
    sources = [(f"arrays[{i}]", a) for i, a in enumerate(arrays)] if arrays is not None else \
        [(str(p), load_arrays(p)) for p in _expand_paths(paths)]
    names, dims = None, None
    feats, labels_raw, cmds = [], [], []
    for src, d in sources:
        if names is None:
            names = resolve_features(features, d)
        parts = [_feature(d, f, src) for f in names]
        n = parts[0].shape[0]
        for f, p in zip(names, parts):
            if p.shape[0] != n:
                raise DataError(f"{src}: feature {f!r} has {p.shape[0]} steps, {names[0]!r} has {n}")
        if dims is None:
            dims = [p.shape[1] for p in parts]
        elif dims != [p.shape[1] for p in parts]:
            raise DataError(f"{src}: feature sizes {[p.shape[1] for p in parts]} differ from the first file's {dims}")
        x = np.concatenate(parts, 1)
        lab = _file_labels(d, label_key, n) if label_key else None
        cmd = _feature(d, command_key, src) if command_key else None
        for s, e in _episode_bounds(d, n, src):
            feats.append(x[s:e])
            labels_raw.append(None if lab is None else lab[s:e])
            cmds.append(None if cmd is None else cmd[s:e])
    label_names = sorted({s for lab in labels_raw if lab is not None for s in np.unique(lab) if s != ""})
    lut = {s: i for i, s in enumerate(label_names)}
    labels = None
    if label_names:
        labels = [np.full(len(f), -1, np.int64) if lab is None else np.array([lut.get(s, -1) for s in lab], np.int64)
                  for f, lab in zip(feats, labels_raw)]
    return Episodes(feats, labels, cmds if command_key else None, names, dims, label_names)


class Normalizer:
    """Per-dimension mean/std of features (and of the optional command), saved as JSON beside the model."""

    def __init__(self, mean, std, feature_names, feature_dims, cmd_mean=None, cmd_std=None, eps: float = 1e-3,
                 feature_weights: dict[str, float] | None = None):
        self.mean = np.asarray(mean, np.float32)
        self.std = np.maximum(np.asarray(std, np.float32), eps)
        self.feature_names, self.feature_dims = list(feature_names), [int(v) for v in feature_dims]
        self.cmd_mean = None if cmd_mean is None else np.asarray(cmd_mean, np.float32)
        self.cmd_std = None if cmd_std is None else np.maximum(np.asarray(cmd_std, np.float32), eps)
        self.feature_weights = dict(feature_weights or {})
        """Weights already folded into ``std`` (kept to say how the normalization was made)."""

    @classmethod
    def fit(cls, eps: Episodes, feature_weights: dict[str, float] | None = None) -> Normalizer:
        """Mean and std per column; ``feature_weights`` {name: W} divides that group's std by W, so its
        normalized values are W times larger and its squared reconstruction error counts W^2 as much."""
        x = np.concatenate(eps.feats)
        c = np.concatenate(eps.commands) if eps.commands else None
        std = np.maximum(x.std(0).astype(np.float32), 1e-3)
        weights = dict(feature_weights or {})
        unknown = sorted(set(weights) - set(eps.feature_names))
        if unknown:
            raise ValueError(f"feature_weights: {unknown} not among the features {list(eps.feature_names)}")
        o = 0
        for name, d in zip(eps.feature_names, eps.feature_dims):
            std[o : o + d] /= weights.get(name, 1.0)
            o += d
        return cls(x.mean(0), std, eps.feature_names, eps.feature_dims,
                   None if c is None else c.mean(0), None if c is None else np.maximum(c.std(0), 1e-3), eps=0.0,
                   feature_weights=weights)

    def normalize(self, x):
        return (x - _like(self.mean, x)) / _like(self.std, x)

    def denormalize(self, x):
        return x * _like(self.std, x) + _like(self.mean, x)

    def normalize_cmd(self, c):
        return (c - _like(self.cmd_mean, c)) / _like(self.cmd_std, c)

    def slices(self) -> dict[str, slice]:
        out, o = {}, 0
        for n, d in zip(self.feature_names, self.feature_dims):
            out[n] = slice(o, o + d)
            o += d
        return out

    def to_dict(self) -> dict:
        tl = lambda a: None if a is None else a.tolist()
        return {"feature_names": self.feature_names, "feature_dims": self.feature_dims, "mean": tl(self.mean),
                "std": tl(self.std), "cmd_mean": tl(self.cmd_mean), "cmd_std": tl(self.cmd_std),
                "feature_weights": self.feature_weights}

    def save(self, path):
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path) -> Normalizer:
        d = json.loads(Path(path).read_text())
        return cls(d["mean"], d["std"], d["feature_names"], d["feature_dims"], d.get("cmd_mean"), d.get("cmd_std"), eps=0.0,
                   feature_weights=d.get("feature_weights"))


def _like(a: np.ndarray, x):
    return torch.as_tensor(a, dtype=x.dtype, device=x.device) if torch.is_tensor(x) else a


class WindowDataset:
    """All windows of ``T`` steps (every ``stride`` steps) lying inside one episode, normalized.

    ``batch(idx)`` -> dict with ``x`` (B, T, D) normalized windows, ``label`` (B,) gait of each window's
    middle step (-1 if unknown; for evaluation only) and, when commands exist, ``command`` (B, C) at m_0.
    """

    def __init__(self, eps: Episodes, T: int, normalizer: Normalizer, stride: int = 1, device="cpu"):
        self.T, self.norm, self.device = int(T), normalizer, torch.device(device)
        self.label_names = eps.label_names
        starts, offset = [], 0
        for f in eps.feats:
            if len(f) >= T:
                starts.append(offset + np.arange(0, len(f) - T + 1, stride))
            offset += len(f)
        if not starts:
            raise DataError(f"no episode has the {T} steps a window needs (longest: {max(map(len, eps.feats))})")
        self.starts = torch.as_tensor(np.concatenate(starts), device=self.device)
        self.steps = torch.as_tensor(normalizer.normalize(np.concatenate(eps.feats)), device=self.device)
        self.step_labels = None if eps.labels is None else torch.as_tensor(np.concatenate(eps.labels), device=self.device)
        self.step_cmd = None if not eps.commands else torch.as_tensor(
            normalizer.normalize_cmd(np.concatenate(eps.commands)), device=self.device)
        self._ar = torch.arange(self.T, device=self.device)

    def __len__(self):
        return len(self.starts)

    @property
    def feature_dim(self) -> int:
        return self.steps.shape[1]

    @property
    def command_dim(self) -> int:
        return 0 if self.step_cmd is None else self.step_cmd.shape[1]

    def batch(self, idx) -> dict[str, torch.Tensor]:
        s = self.starts[torch.as_tensor(idx, device=self.device)]
        out = {"x": self.steps[s[:, None] + self._ar]}
        out["label"] = self.step_labels[s + self.T // 2] if self.step_labels is not None else torch.full_like(s, -1)
        if self.step_cmd is not None:
            out["command"] = self.step_cmd[s]
        return out

    def sample(self, batch_size: int, gen: torch.Generator) -> dict[str, torch.Tensor]:
        idx = torch.randint(len(self), (batch_size,), generator=gen, device=gen.device)
        return self.batch(idx.to(self.device))

    def all(self, max_windows: int | None = None, seed: int = 0) -> dict[str, torch.Tensor]:
        n = len(self)
        if max_windows is None or n <= max_windows:
            return self.batch(torch.arange(n))
        g = torch.Generator().manual_seed(seed)
        return self.batch(torch.randperm(n, generator=g)[:max_windows].sort().values)
