"""Run configuration: defaults, per-model overrides and ``key=value`` parsing for the CLI."""

from __future__ import annotations

import ast
import math

DEFAULTS = {
    "model": "cvae_prior",  # ae | vae | vqvae | cvae | cvae_prior
    "data": "",  # PATH[,PATH]: .npz/.pt files or folders; "toy" = synthetic multi-gait set (tools/latent/toy.py)
    "out": "logs/latent/run",
    "features": "default",  # comma list of per-step array names, or "default"
    # "NAME=W[,NAME=W]": feature group NAME counts W^2 times as much in the reconstruction loss (its
    # columns are scaled by W after the z-score); "" = every group 1. The style model's encoder then
    # has to carry that group (e.g. foot_contact, which otherwise is 4 of 35 columns).
    "feature_weights": "",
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
        cfg[k] = _typed(k, v, DEFAULTS[k])
    for k, (low, above) in _LOWER_BOUNDS.items():
        if cfg[k] < low or (above and cfg[k] == low):
            raise ValueError(f"{k}: expected a value {'>' if above else '>='} {low:g}, got {cfg[k]!r}")
    parse_feature_weights(cfg["feature_weights"])
    for k in ("val_frac", "ood_quantile"):
        if not 0.0 <= cfg[k] < 1.0:
            raise ValueError(f"{k}: expected a fraction in [0, 1), got {cfg[k]!r}")
    return cfg


# (bound, strictly above it): sizes and counts are at least 1, weights and schedules at least 0.
_POSITIVE = ("window", "stride", "steps", "batch_size", "hidden", "layers", "log_every", "val_every", "latent_dim",
             "n_tokens", "code_dim", "n_embed", "n_codes", "n_classes", "toy_episodes", "toy_len", "K", "eval_windows",
             "plan_states", "lr", "tau_start", "tau_end", "plan_temperature")
_NON_NEGATIVE = ("threads", "grad_clip", "beta", "beta_start", "beta_anneal_steps", "vq_beta", "restart_every",
                 "restart_min_uses", "tau_anneal_steps", "prior_weight", "entropy_weight", "plan_temperature_hot")
_LOWER_BOUNDS = {**{k: (0, True) for k in _POSITIVE}, **{k: (0, False) for k in _NON_NEGATIVE}}


def _typed(key: str, value, default):
    """``value`` as the type of ``default``; a ``ValueError`` naming the key when it is not one."""
    if isinstance(default, bool):
        if isinstance(value, bool):
            return value
        if str(value).lower() in ("1", "true", "yes", "on", "0", "false", "no", "off"):
            return str(value).lower() in ("1", "true", "yes", "on")
        raise ValueError(f"{key}: expected true or false, got {value!r}")
    if isinstance(default, int):
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ValueError(f"{key}: expected an integer, got {value!r}")
    if isinstance(default, float):
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if isinstance(value, bool) or not math.isfinite(number):
            raise ValueError(f"{key}: expected a finite number, got {value!r}")
        return number
    if isinstance(value, (tuple, list)):
        return ",".join(map(str, value))
    return str(value)


def parse_feature_weights(spec: str) -> dict[str, float]:
    """``"foot_contact=3,joint_vel=0.5"`` -> {name: weight}; a ``ValueError`` naming ``feature_weights``."""
    out: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in str(spec).split(","))):
        name, eq, value = part.partition("=")
        try:
            weight = float(value) if eq else math.nan
        except ValueError:
            weight = math.nan
        if not name.strip() or not (math.isfinite(weight) and weight > 0):
            raise ValueError(f"feature_weights: expected NAME=WEIGHT with a weight > 0 (comma-separated), got {part!r}")
        out[name.strip()] = weight
    return out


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
