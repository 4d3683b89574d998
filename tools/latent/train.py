"""Training loop: data -> normalization -> model -> Adam, with a tqdm bar, TensorBoard and a checkpoint folder.

Checkpoint folder ``out``: ``model.pt`` (state dict + config + shapes), ``config.json``,
``normalization.json`` (per-dimension mean/std, feature names/dims), ``history.json`` (logged losses),
``tb/`` (TensorBoard events).
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import torch

from legged_lab.utils.torch_file import load_torch_file

from .config import make_config, parse_feature_weights
from .data import Episodes, Normalizer, WindowDataset, load_episodes
from .models import build_model


def resolve_device(device: str | None) -> torch.device:
    if device in (None, "", "auto"):
        return torch.device("cuda:0" if torch.cuda.is_available() else "cpu")
    if str(device).startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device: {device!r} requested but no CUDA GPU is available; use device=cpu")
    return torch.device(device)


def seed_all(seed: int):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def load_data(cfg: dict, data=None) -> Episodes:
    """Episodes for ``data`` (default ``cfg["data"]``); ``toy`` generates the synthetic set in memory."""
    data = cfg["data"] if data is None else data
    cmd = cfg["command_key"] or None
    if data == "toy" or data.startswith("toy:"):
        from . import toy

        seed = int(data.split(":")[1]) if ":" in data else cfg["seed"]
        arr = toy.generate(n_episodes=cfg["toy_episodes"], episode_len=cfg["toy_len"], seed=seed)
        return load_episodes(None, cfg["features"], cfg["label_key"] or None, cmd, arrays=[arr])
    return load_episodes(data, cfg["features"], cfg["label_key"] or None, cmd)


def make_datasets(cfg: dict, device) -> tuple[WindowDataset, WindowDataset | None, Normalizer]:
    eps = load_data(cfg)
    tr, va = eps.split(cfg["val_frac"], cfg["seed"])
    norm = Normalizer.fit(tr, parse_feature_weights(cfg.get("feature_weights", "")))
    ds_tr = WindowDataset(tr, cfg["window"], norm, cfg["stride"], device)
    ds_va = None
    if len(va):
        try:
            ds_va = WindowDataset(va, cfg["window"], norm, cfg["stride"], device)
        except ValueError:
            ds_va = None
    return ds_tr, ds_va, norm


@torch.no_grad()
def validate(model, ds: WindowDataset, step: int, max_windows: int = 2048) -> dict:
    model.eval()
    b = ds.all(max_windows)
    loss, logs = model.loss(b["x"], step, b.get("command"))
    logs["loss"] = loss.item()
    logs["recon_det"] = torch.nn.functional.mse_loss(model.reconstruct(b["x"]), b["x"]).item()
    model.train()
    return logs


def train(overrides: dict | None = None, log=None) -> dict:
    """Train one model; returns ``{"out", "history", "val", "config"}``."""
    cfg = make_config(overrides)
    if not cfg["data"]:
        raise ValueError("data: give PATH[,PATH] (.npz/.pt files or folders) or data=toy")
    log = log or (lambda m: None)
    seed_all(cfg["seed"])
    if cfg["threads"] > 0:
        torch.set_num_threads(cfg["threads"])
    device = resolve_device(cfg["device"])
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    ds_tr, ds_va, norm = make_datasets(cfg, device)
    log(f"{len(ds_tr)} train / {0 if ds_va is None else len(ds_va)} val windows of T={cfg['window']}, "
        f"D={ds_tr.feature_dim} ({','.join(norm.feature_names)}) on {device}")
    model = build_model(cfg, cfg["window"], ds_tr.feature_dim, ds_tr.command_dim).to(device)
    opt = torch.optim.Adam(model.parameters(), lr=cfg["lr"])
    gen = torch.Generator(device=device).manual_seed(cfg["seed"])

    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    writer = SummaryWriter(str(out / "tb"))
    history, val = [], {}
    bar = tqdm(range(cfg["steps"]), desc=f"train {cfg['model']}", disable=not cfg["progress"], dynamic_ncols=True)
    model.train()
    for step in bar:
        b = ds_tr.sample(cfg["batch_size"], gen)
        loss, logs = model.loss(b["x"], step, b.get("command"))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if cfg["grad_clip"] > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), cfg["grad_clip"])
        opt.step()
        logs.update(model.on_step(step + 1, b["x"]))
        logs["loss"] = loss.item()
        if step % cfg["log_every"] == 0 or step == cfg["steps"] - 1:
            history.append({"step": step, **logs})
            for k, v in logs.items():
                writer.add_scalar(f"train/{k}", v, step)
            bar.set_postfix(loss=f"{logs['loss']:.4f}", recon=f"{logs['recon']:.4f}")
        if ds_va is not None and ((step + 1) % cfg["val_every"] == 0 or step == cfg["steps"] - 1):
            val = validate(model, ds_va, step)
            for k, v in val.items():
                writer.add_scalar(f"val/{k}", v, step)
    writer.close()
    save_checkpoint(out, model, cfg, norm, ds_tr.command_dim, history)
    log(f"saved {out}  (final train loss {history[-1]['loss']:.4f}" + (f", val recon {val['recon_det']:.4f})" if val else ")"))
    return {"out": str(out), "history": history, "val": val, "config": cfg}


def save_checkpoint(out, model, cfg, norm: Normalizer, command_dim: int, history=None):
    out = Path(out)
    torch.save({"state_dict": model.state_dict(), "config": cfg, "T": model.T, "D": model.D,
                "command_dim": command_dim}, out / "model.pt")
    (out / "config.json").write_text(json.dumps(cfg, indent=1))
    norm.save(out / "normalization.json")
    if history is not None:
        (out / "history.json").write_text(json.dumps(history))


def load_checkpoint(ckpt, device="cpu"):
    """-> (model in eval mode, config, normalizer)."""
    ckpt = Path(ckpt)
    if not (ckpt / "model.pt").is_file():
        raise ValueError(f"ckpt: {ckpt} has no model.pt (expected the out= folder of python -m tools.latent train)")
    d = load_torch_file(ckpt / "model.pt", "a model of python -m tools.latent train", "ckpt", map_location=device)
    missing = [k for k in ("config", "T", "D", "command_dim", "state_dict") if not isinstance(d, dict) or k not in d]
    if missing:
        raise ValueError(f"ckpt: {ckpt / 'model.pt'} is not a model of python -m tools.latent train "
                         f"(missing {missing})")
    if not (ckpt / "normalization.json").is_file():
        raise ValueError(f"ckpt: {ckpt} has no normalization.json (written with model.pt by python -m tools.latent train)")
    model = build_model(d["config"], d["T"], d["D"], d["command_dim"]).to(device)
    model.load_state_dict(d["state_dict"])
    model.eval()
    return model, d["config"], Normalizer.load(ckpt / "normalization.json")
