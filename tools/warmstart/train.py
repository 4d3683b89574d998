"""Train the warm-start network on a dataset directory (``dataset.load``: kept jumps only)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import dataset
from .network import train


def train_from_dir(data_dir: str, out_path: str, epochs: int = 2000, lr: float = 1e-3, seed: int = 0) -> dict:
    data = dataset.load(data_dir)
    x, y = data["command"].astype(np.float64), data["traj"].astype(np.float64)
    with open(Path(data_dir) / "meta.json") as f:
        robot = json.load(f)["robot"]
    net, hist = train(x, y, epochs=epochs, lr=lr, seed=seed, log_every=max(1, epochs // 10),
                      meta={"robot": robot, "data": str(data_dir), "seeds": data["seed"].tolist()})
    net.save(out_path)
    summary = {k: v for k, v in hist.items() if not isinstance(v, list)}
    summary.update(rows=len(x), out=out_path, epochs=epochs, lr=lr, seed=seed)
    Path(out_path).with_suffix(".json").write_text(json.dumps({**summary, "val_mse": hist["val_mse"][::10],
                                                               "train_mse": hist["train_mse"][::10]}, indent=1))
    return summary
