"""Run configuration: defaults, per-model overrides and ``key=value`` parsing for the CLI."""

from __future__ import annotations

import ast

DEFAULTS = {
    "model": "cvae_prior",  # ae | vae | vqvae | cvae | cvae_prior
    "data": "",  # PATH[,PATH]: .npz/.pt files or folders; "toy" = synthetic multi-gait set (tools/latent/toy.py)
    "out": "logs/latent/run",
    "features": "default",  # comma list of per-step array names, or "default"
    "label_key": "gait",  # per-step labels used only by evaluation
    "command_key": "",  # optional command fed to the prior (e.g. "command")
    "window": 16,  # T
    "stride": 1,
    "val_frac": 0.15,
    "steps": 2000,
    "batch_size": 256,
    "lr": 1e-3,
    "grad_clip": 1.0,
    "seed": 0,
    "device": "auto",
    "threads": 0,  # torch CPU threads (0 = leave torch's default)
    "arch": "mlp",  # mlp | conv (see models/nets.py)
    "hidden": 256,
    "layers": 2,
    "log_every": 25,
    "val_every": 200,
    "progress": True,
    # ae / vae
    "latent_dim": 16,
    "beta": 1e-2,
    "beta_start": 0.0,
    "beta_anneal_steps": 500,
    # vqvae
    "n_tokens": 2,
    "code_dim": 16,
    "n_embed": 64,
    "vq_beta": 0.25,
    "restart_every": 100,
    "restart_min_uses": 1.0,
    # cvae / cvae_prior
    "n_codes": 8,
    "n_classes": 8,
    "tau_start": 2.0,
    "tau_end": 0.3,
    "tau_anneal_steps": 1000,
    "hard": True,
    "prior_weight": 1.0,
    "entropy_weight": 0.0,
    # toy data (data=toy)
    "toy_episodes": 24,
    "toy_len": 200,
    # evaluation
    "K": 16,
    "eval_windows": 4000,
    "plan_states": 512,
    "plan_temperature": 1.0,  # prior logits / temperature when planning (1 = the prior as trained)
    "plan_temperature_hot": 3.0,  # also report planner metrics "*_hot" at this flatter prior (0 = skip)
    "ood_quantile": 0.95,
}
MODEL_NAMES = ("ae", "vae", "vqvae", "cvae", "cvae_prior")
MODEL_DEFAULTS = {"cvae": {"prior_weight": 0.0}}


def make_config(overrides: dict | None = None) -> dict:
    overrides = dict(overrides or {})
    cfg = dict(DEFAULTS)
    cfg.update(MODEL_DEFAULTS.get(overrides.get("model", cfg["model"]), {}))
    unknown = sorted(set(overrides) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"unknown config keys {unknown}; valid: {sorted(DEFAULTS)}")
    cfg.update(overrides)
    if cfg["model"] not in MODEL_NAMES:
        raise ValueError(f"model: expected one of {list(MODEL_NAMES)}, got {cfg['model']!r}")
    for k, v in list(cfg.items()):
        d = DEFAULTS[k]
        if isinstance(d, bool):
            cfg[k] = v if isinstance(v, bool) else str(v).lower() in ("1", "true", "yes", "on")
        elif isinstance(d, int):
            cfg[k] = int(v)
        elif isinstance(d, float):
            cfg[k] = float(v)
        elif isinstance(d, str) and isinstance(v, (tuple, list)):
            cfg[k] = ",".join(map(str, v))
        elif isinstance(d, str):
            cfg[k] = str(v)
    return cfg


def parse_value(s: str):
    try:
        return ast.literal_eval(s)
    except (ValueError, SyntaxError):
        return s


def parse_kv(args: list[str]) -> dict:
    out = {}
    for a in args:
        if "=" not in a:
            raise ValueError(f"expected key=value, got {a!r}")
        k, v = a.split("=", 1)
        out[k.strip().lstrip("-").replace("-", "_")] = parse_value(v)
    return out
