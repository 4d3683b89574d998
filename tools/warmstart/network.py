"""The warm-start network: an MLP from the 5 command parameters to the whole trajectory vector.

Two hidden layers of 256 ReLU units; inputs and outputs are standardized with the training set's
mean and standard deviation, which are saved in the checkpoint beside the weights (``save`` /
``load``), so a loaded network maps raw commands to raw trajectories exactly as the trained one.
Training: MSE on the standardized outputs, Adam. ``WarmStartNet.predict`` evaluates one command
with numpy (no torch dispatch), which is what the direct-output setup times.

``KindSplitNet`` is one such MLP per command kind (flat: obstacle height 0; obstacle), picked by
the command. One MLP for both kinds must bend around the jump in the solutions at height 0, and
the hard obstacle rows cost the flat rows their accuracy: on the last refinement round's held-out
flat rows its error is 6.7x smaller when three quarters of the obstacle rows are left out of
training, and with one network per kind the benchmark's flat network starts take 1.14 IPOPT
iterations on average against 1.99 with one network for both kinds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from legged_lab.utils.torch_file import load_torch_file

from .sampling import NAMES

HIDDEN = 256
KINDS = ("flat", "obstacle")
HEIGHT_INDEX = NAMES.index("height")  # the obstacle height's column of a (5,) command
STD_FLOOR = 1e-6  # outputs that never vary (start pose, zero forces in flight) get unit scale


@dataclass
class Normalizer:
    mean: np.ndarray  # (d,)
    std: np.ndarray  # (d,), 1 where the training data never varied
    const: np.ndarray | None = None  # (d,) bool: never varied; denormalize returns the mean there exactly

    @classmethod
    def fit(cls, x: np.ndarray) -> Normalizer:
        std = x.std(axis=0)
        const = std <= STD_FLOOR
        return cls(x.mean(axis=0), np.where(const, 1.0, std), const)

    def normalize(self, x):
        return (x - self.mean) / self.std

    def denormalize(self, z):
        scale = self.std if self.const is None else np.where(self.const, 0.0, self.std)
        return z * scale + self.mean


class MLP(nn.Module):
    def __init__(self, d_in: int, d_out: int, hidden: int = HIDDEN):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(d_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                 nn.Linear(hidden, d_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, d_in) standardized commands -> (B, d_out) standardized trajectories."""
        return self.net(x)


class WarmStartNet:
    """MLP plus its normalizers; ``predict`` maps a raw (5,) command to the raw trajectory vector."""

    def __init__(self, mlp: MLP, x_norm: Normalizer, y_norm: Normalizer, meta: dict | None = None):
        self.mlp, self.x_norm, self.y_norm, self.meta = mlp, x_norm, y_norm, dict(meta or {})
        self._refresh()

    def _refresh(self) -> None:
        # numpy float32 copies of the (float32) weights for the single-command fast path; the output
        # scale is folded into the last layer: out = h @ (W * s) + (b * s + mean)
        lin = [m for m in self.mlp.net if isinstance(m, nn.Linear)]
        self._w = [(m.weight.detach().numpy().T.copy(), m.bias.detach().numpy().copy()) for m in lin[:-1]]
        scale = self.y_norm.std if self.y_norm.const is None else np.where(self.y_norm.const, 0.0, self.y_norm.std)
        w_last, b_last = lin[-1].weight.detach().double().numpy().T, lin[-1].bias.detach().double().numpy()
        self._w_out = (w_last * scale).astype(np.float32)
        self._b_out = b_last * scale + self.y_norm.mean  # float64: the raw output offsets (e.g. joint angles)

    def predict(self, cmd: np.ndarray) -> np.ndarray:
        """(5,) or (B, 5) raw commands -> (d_out,) or (B, d_out) raw trajectory vectors (float64)."""
        h = self.x_norm.normalize(np.asarray(cmd, dtype=np.float64)).astype(np.float32)
        for w, b in self._w:
            h = h @ w + b
            np.maximum(h, 0.0, out=h)
        return (h @ self._w_out) + self._b_out

    def predict_torch(self, cmd: np.ndarray) -> np.ndarray:
        """Same as ``predict`` through the torch module (the reference the fast path is tested against)."""
        x = torch.as_tensor(self.x_norm.normalize(np.atleast_2d(cmd)), dtype=torch.float32)
        with torch.no_grad():
            z = self.mlp(x).double().numpy()
        out = self.y_norm.denormalize(z)
        return out[0] if np.ndim(cmd) == 1 else out

    def checkpoint(self) -> dict:
        return {"state_dict": self.mlp.state_dict(), "x_mean": self.x_norm.mean, "x_std": self.x_norm.std,
                "x_const": self.x_norm.const, "y_const": self.y_norm.const,
                "y_mean": self.y_norm.mean, "y_std": self.y_norm.std, "d_in": len(self.x_norm.mean),
                "d_out": len(self.y_norm.mean), "meta": self.meta}

    def save(self, path: str) -> None:
        torch.save(self.checkpoint(), path)

    @classmethod
    def load(cls, path: str) -> WarmStartNet:
        return cls.from_checkpoint(load_torch_file(path, "a warm-start checkpoint"), path)

    @classmethod
    def from_checkpoint(cls, ck: dict, path: str) -> WarmStartNet:
        for key in ("state_dict", "x_mean", "x_std", "y_mean", "y_std", "d_in", "d_out"):
            if key not in ck:
                raise ValueError(f"{path}: not a warm-start checkpoint (missing {key!r})")
        mlp = MLP(int(ck["d_in"]), int(ck["d_out"]))
        mlp.load_state_dict(ck["state_dict"])
        mlp.eval()
        return cls(mlp, Normalizer(ck["x_mean"], ck["x_std"], ck.get("x_const")),
                   Normalizer(ck["y_mean"], ck["y_std"], ck.get("y_const")), ck.get("meta"))


def is_obstacle(x: np.ndarray) -> np.ndarray:
    """(5,) or (B, 5) raw commands -> () or (B,) bool: the command has an obstacle (height > 0)."""
    return np.asarray(x)[..., HEIGHT_INDEX] > 0


def kind_rows(x: np.ndarray) -> dict[str, np.ndarray]:
    """(B, 5) raw commands -> {kind: (B,) bool}, the rows of each of ``KINDS``."""
    obstacle = is_obstacle(x)
    return {"flat": ~obstacle, "obstacle": obstacle}


class KindSplitNet:
    """One ``WarmStartNet`` per command kind (``KINDS``), each used for its kind's commands only."""

    def __init__(self, nets: dict[str, WarmStartNet], meta: dict | None = None):
        if set(nets) != set(KINDS):
            raise ValueError(f"KindSplitNet: need one network per kind {KINDS}, got {sorted(nets)}")
        d_out = {k: len(n.y_norm.mean) for k, n in nets.items()}
        if len(set(d_out.values())) != 1:
            raise ValueError(f"KindSplitNet: the kinds' networks have different output sizes {d_out}")
        self.nets, self.meta = nets, dict(meta or {})

    def predict(self, cmd: np.ndarray) -> np.ndarray:
        """(5,) or (B, 5) raw commands -> (d_out,) or (B, d_out) raw vectors, each from its kind's net."""
        cmd = np.asarray(cmd, dtype=np.float64)
        if cmd.ndim == 1:
            return self.nets[KINDS[int(is_obstacle(cmd))]].predict(cmd)
        out = np.empty((len(cmd), len(self.nets["flat"].y_norm.mean)))
        for kind, rows in kind_rows(cmd).items():
            if rows.any():
                out[rows] = self.nets[kind].predict(cmd[rows])
        return out

    def save(self, path: str) -> None:
        torch.save({"by_kind": {k: n.checkpoint() for k, n in self.nets.items()}, "meta": self.meta}, path)


def load_net(path: str) -> WarmStartNet | KindSplitNet:
    """A saved ``WarmStartNet`` or ``KindSplitNet``, whichever the file holds."""
    ck = load_torch_file(path, "a warm-start checkpoint")
    if isinstance(ck, dict) and "by_kind" in ck:
        missing = set(KINDS) - set(ck["by_kind"])
        if missing:
            raise ValueError(f"{path}: a per-kind warm-start checkpoint without the {sorted(missing)} network")
        return KindSplitNet({k: WarmStartNet.from_checkpoint(ck["by_kind"][k], f"{path} [{k}]") for k in KINDS},
                            ck.get("meta"))
    if not isinstance(ck, dict):
        raise ValueError(f"{path}: not a warm-start checkpoint (a {type(ck).__name__}, expected a dict)")
    return WarmStartNet.from_checkpoint(ck, path)


def train_by_kind(x: np.ndarray, y: np.ndarray, meta: dict | None = None, **kwargs):
    """``train`` once per command kind on that kind's rows. Returns (KindSplitNet, {kind: history})."""
    nets, hists = {}, {}
    for kind, rows in kind_rows(x).items():
        if rows.sum() < 2:
            raise ValueError(f"train_by_kind: {int(rows.sum())} {kind} rows; each kind needs at least 2")
        nets[kind], hists[kind] = train(x[rows], y[rows], meta={**(meta or {}), "kind_of_commands": kind}, **kwargs)
    return KindSplitNet(nets, meta), hists


def train(x: np.ndarray, y: np.ndarray, epochs: int = 2000, lr: float = 1e-3, batch: int = 128, seed: int = 0,
          val_fraction: float = 0.1, weight_decay: float = 0.0, log_every: int = 0, meta: dict | None = None,
          row_repeats: np.ndarray | None = None):
    """Fit the MLP on (n, 5) commands and (n, d) trajectories. Returns (net, history dict).

    A seeded ``val_fraction`` of the rows is held out; the returned weights are the ones with the
    lowest validation MSE (standardized units); ``val_rows`` in the history lists the held-out rows.
    ``row_repeats`` (n,) ints: how many times each training row enters an epoch (0 leaves it out,
    more oversamples it); the validation MSE stays unweighted.
    """
    if x.ndim != 2 or y.ndim != 2 or len(x) != len(y) or len(x) < 2:
        raise ValueError(f"train: need matching (n, d) arrays with n >= 2, got x {x.shape}, y {y.shape}")
    if row_repeats is not None and (np.shape(row_repeats) != (len(x),) or np.any(np.asarray(row_repeats) < 0)):
        raise ValueError(f"train: row_repeats must be ({len(x)},) counts >= 0, got shape {np.shape(row_repeats)}")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    idx = rng.permutation(len(x))
    n_val = max(1, int(round(val_fraction * len(x)))) if len(x) >= 10 else 0
    val, tr = idx[:n_val], idx[n_val:]
    epoch_rows = tr if row_repeats is None else np.repeat(tr, np.asarray(row_repeats, dtype=int)[tr])
    x_norm, y_norm = Normalizer.fit(x[tr]), Normalizer.fit(y[tr])
    xt = torch.as_tensor(x_norm.normalize(x), dtype=torch.float32)
    yt = torch.as_tensor(y_norm.normalize(y), dtype=torch.float32)
    mlp = MLP(x.shape[1], y.shape[1])
    opt = torch.optim.Adam(mlp.parameters(), lr=lr, weight_decay=weight_decay)
    best, best_state, hist = np.inf, None, {"train_mse": [], "val_mse": []}
    t0 = time.perf_counter()
    gen = torch.Generator().manual_seed(seed)
    for ep in range(epochs):
        mlp.train()
        perm = torch.as_tensor(epoch_rows)[torch.randperm(len(epoch_rows), generator=gen)]
        total = 0.0
        for i in range(0, len(perm), batch):
            b = perm[i:i + batch]
            loss = nn.functional.mse_loss(mlp(xt[b]), yt[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
        hist["train_mse"].append(total / len(epoch_rows))
        mlp.eval()
        with torch.no_grad():
            v = float(nn.functional.mse_loss(mlp(xt[val]), yt[val])) if n_val else hist["train_mse"][-1]
        hist["val_mse"].append(v)
        if v < best:
            best, best_state = v, {k: t.clone() for k, t in mlp.state_dict().items()}
        if log_every and (ep % log_every == 0 or ep == epochs - 1):
            print(f"epoch {ep:5d}  train {hist['train_mse'][-1]:.4f}  val {v:.4f}  ({time.perf_counter() - t0:.1f} s)")
    mlp.load_state_dict(best_state)
    mlp.eval()
    hist.update(best_val_mse=best, n_train=len(tr), n_val=n_val, val_rows=val.tolist(),
                seconds=time.perf_counter() - t0)
    return WarmStartNet(mlp, x_norm, y_norm, meta), hist
