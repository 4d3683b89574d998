"""Train the warm-start network on a dataset directory (``dataset.load``: kept jumps only)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import dataset
from .network import train, train_by_kind


def summarize(hist: dict, curves: bool = True) -> dict:
    """A training history's scalars (and every 10th epoch of its curves): one net's, or per kind."""
    if "flat" in hist:  # train_by_kind's {kind: history}
        return {kind: summarize(h, curves) for kind, h in hist.items()}
    out = {k: v for k, v in hist.items() if not isinstance(v, list)}
    if curves:
        out.update(val_mse=hist["val_mse"][::10], train_mse=hist["train_mse"][::10])
    return out


def train_from_dir(data_dir: str, out_path: str, epochs: int = 2000, lr: float = 1e-3, seed: int = 0,
                   by_kind: bool = False) -> dict:
    """``by_kind``: one network per command kind (``network.KindSplitNet``) instead of one for all."""
    data = dataset.load(data_dir)
    x, y = data["command"].astype(np.float64), data["traj"].astype(np.float64)
    with open(Path(data_dir) / "meta.json") as f:
        robot = json.load(f)["robot"]
    fit = train_by_kind if by_kind else train
    net, hist = fit(x, y, epochs=epochs, lr=lr, seed=seed, log_every=max(1, epochs // 10),
                    meta={"robot": robot, "data": str(data_dir), "seeds": data["seed"].tolist()})
    net.save(out_path)
    summary = {**summarize(hist, curves=False), "rows": len(x), "out": out_path, "epochs": epochs, "lr": lr,
               "seed": seed, "by_kind": by_kind}
    Path(out_path).with_suffix(".json").write_text(json.dumps({**summary, "history": summarize(hist)}, indent=1))
    return summary
