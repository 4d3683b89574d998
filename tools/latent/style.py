"""A trained categorical VAE + prior packed into one file for control: the style model of latent-style tasks.

``export_style(ckpt_dir, data, path)`` writes ``path`` (a torch file) with the model weights and config,
its normalization (so raw per-step features go in), the per-step feature names and sizes, a code
library per gait, and optionally a gait classifier (``gait_classifier.py``). ``StyleModel.load(path)``
gives a module on a device with

- ``encode_logits(window)``: raw feature windows (B, T, D) -> encoder logits (B, n_codes, n_classes);
- ``plan(m0, command, K)``: best-of-K planner (``planner.py``) from raw current states (B, D) and,
  when the prior was trained with one, raw commands (B, C) -> one-hot codes (B, n_codes, n_classes);
- ``sample_library(gait, gen)``: per row a code drawn from gait ``gait[b]``'s library -> one-hot codes;
- ``motion_distance(window, motion)`` and ``library_motion_distance(window)``: how far raw windows are
  from decoded motion (one per row, or every gait's decoded library, ``library_motion``), with the
  feature groups weighted alike or as ``group_weight({group: factor})`` gives;
- ``gait_of(code)``: the gait whose decoded library windows lie nearest a code's decoded window.

The library of a gait holds the encoder's codes of that gait's data windows (the most frequent
``max_codes`` code tuples, weighted by frequency), keeping only codes of which at least ``min_purity``
of all uses are in that gait (a code that trot and pace share commands neither). Gait labels only choose which codes belong to
which named gait, for forcing a style and for evaluation; the model never trained on them.
Everything is batched tensor work, no host synchronization (for use inside an env step); with
``gen=None`` the draws use torch's default generator, which a captured CUDA graph replays correctly.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path

import numpy as np
import torch
from torch import nn

from legged_lab.utils.torch_file import load_torch_file

from .data import Normalizer, WindowDataset, load_episodes
from .models import build_model
from .models.cvae import CategoricalVAE, one_hot
from .planner import plan as plan_best_of_k

FORMAT = "legged_lab.latent_style/1"
STYLE_FEATURES = "joint_pos,joint_vel,base_ang_vel_b,projected_gravity,base_height,foot_contact"
"""The per-step features of latent-style-go1's style model: all measured by the env as in the data
(``tasks.latent_style.command.env_feature``). Base linear velocity is left out: the task commands the
velocity separately, and a style code that encoded speed would fight that command."""


def save_deflated(obj, path) -> None:
    """``torch.save(obj, path)`` with every entry of the zip file deflated; ``torch.load`` reads it as it
    reads any torch file (not with ``mmap=True``). Float weights shrink by about 8 %."""
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    buffer.seek(0)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(buffer) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info.filename))


@torch.no_grad()
def export_style(ckpt_dir, data, path, classifier=None, max_codes: int = 64, min_purity: float = 0.0,
                 device="cpu") -> dict:
    """Pack checkpoint folder ``ckpt_dir`` (a cvae_prior) and the library of ``data`` into ``path``."""
    from .train import load_checkpoint

    model, cfg, norm = load_checkpoint(ckpt_dir, device)
    if not isinstance(model, CategoricalVAE):
        raise ValueError(f"{ckpt_dir}: style export needs a categorical VAE (model=cvae_prior), got {cfg['model']!r}")
    eps = load_episodes(data, ",".join(norm.feature_names), cfg["label_key"] or "gait", None)
    if not eps.label_names:
        raise ValueError(f"data {data}: no gait labels ({cfg['label_key']!r}); the library needs them to name gaits")
    ds = WindowDataset(eps, cfg["window"], norm, 1, device)
    b = ds.all()
    codes = model.codes(b["x"]).cpu().numpy()
    labels = b["label"].cpu().numpy()
    # Count every code tuple per gait: a code shared by several gaits says little about any of them.
    all_tuples, inverse = np.unique(codes, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    n_gaits = len(eps.label_names)
    table = np.zeros((len(all_tuples), n_gaits), np.int64)
    np.add.at(table, (inverse[labels >= 0], labels[labels >= 0]), 1)
    library, weights, stats = [], [], {}
    for g, name in enumerate(map(str, eps.label_names)):
        counts = table[:, g]
        share = counts / np.maximum(table.sum(1), 1)  # how much of the code's use is this gait's
        keep = np.flatnonzero((counts > 0) & (share >= min_purity))
        if len(keep) == 0:
            raise ValueError(f"style export: gait {name!r} has no code with >= {min_purity:.0%} of its uses in "
                             "that gait; lower min_purity")
        keep = keep[np.argsort(-counts[keep])][:max_codes]
        library.append(torch.as_tensor(all_tuples[keep]))
        weights.append(torch.as_tensor(counts[keep], dtype=torch.float32))
        stats[name] = {"windows": int(counts.sum()), "distinct_codes": int((counts > 0).sum()),
                       "library_codes": int(len(keep)), "library_coverage": float(counts[keep].sum() / counts.sum()),
                       "library_purity": float((counts[keep] / table[keep].sum(1)).mean())}
    M = max(len(c) for c in library)
    lib = torch.zeros(len(library), M, model.n_codes, dtype=torch.long)
    w = torch.zeros(len(library), M)
    for g, (c, cw) in enumerate(zip(library, weights)):
        lib[g, : len(c)], w[g, : len(c)] = c, cw / cw.sum()
    blob = {"format": FORMAT, "state_dict": {k: v.cpu() for k, v in model.state_dict().items()}, "config": cfg,
            "T": model.T, "D": model.D, "command_dim": model.command_dim, "normalization": norm.to_dict(),
            "gait_names": [str(s) for s in eps.label_names], "library": lib, "library_weights": w, "library_stats": stats,
            "classifier": None if classifier is None else classifier.to_dict()}
    save_deflated(blob, path)
    return stats


class StyleModel(nn.Module):
    def __init__(self, blob: dict, source: str = "<memory>"):
        super().__init__()
        found = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
        if found != FORMAT:
            raise ValueError(f"{source}: not a style model file (format {found!r}, expected {FORMAT!r})")
        self.cfg = blob["config"]
        self.model: CategoricalVAE = build_model(self.cfg, blob["T"], blob["D"], blob["command_dim"])
        self.model.load_state_dict(blob["state_dict"])
        self.model.eval()
        self.model.requires_grad_(False)
        norm = Normalizer(**{k: blob["normalization"][k] for k in ("mean", "std", "feature_names", "feature_dims")},
                          cmd_mean=blob["normalization"].get("cmd_mean"), cmd_std=blob["normalization"].get("cmd_std"),
                          eps=0.0)
        self.feature_names, self.feature_dims = norm.feature_names, norm.feature_dims
        self.register_buffer("mean", torch.as_tensor(norm.mean))
        self.register_buffer("std", torch.as_tensor(norm.std))
        has_cmd = norm.cmd_mean is not None and blob["command_dim"] > 0
        self.register_buffer("cmd_mean", torch.as_tensor(norm.cmd_mean) if has_cmd else torch.zeros(0))
        self.register_buffer("cmd_std", torch.as_tensor(norm.cmd_std) if has_cmd else torch.ones(0))
        self.register_buffer("library", blob["library"])  # (G, M, n_codes) class ids
        self.register_buffer("library_weights", blob["library_weights"])  # (G, M), rows sum to 1
        self.gait_names = list(blob["gait_names"])
        self.library_stats = blob.get("library_stats", {})
        self.classifier_dict = blob.get("classifier")
        self.T, self.D = int(blob["T"]), int(blob["D"])
        self.n_codes, self.n_classes = self.model.n_codes, self.model.n_classes
        self.command_dim = int(blob["command_dim"])
        # Each feature group counts alike in a motion distance, whatever its width (12 joint angles, 1 height).
        weight = torch.cat([torch.full((d,), 1.0 / d) for d in self.feature_dims]) / len(self.feature_dims)
        self.register_buffer("feature_weight", weight)  # (D,), sums to 1
        G, M = self.library.shape[:2]
        with torch.no_grad():
            decoded = self.model.decode(one_hot(self.library.flatten(0, 1), self.n_classes).float())
        self.register_buffer("library_motion", decoded.view(G, M, self.T, self.D))
        """(G, M, T, D) each library code's decoded window, normalized features."""

    @classmethod
    def load(cls, path, device="cpu") -> StyleModel:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"style model file {str(p)!r} not found (write it with tools.latent.style.export_style)")
        return cls(load_torch_file(p, "a style model file of tools.latent.style.export_style"), str(p)).to(device)

    @property
    def code_dim(self) -> int:
        return self.n_codes * self.n_classes

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def encode_logits(self, window: torch.Tensor) -> torch.Tensor:
        """Raw windows (B, T, D) -> encoder logits (B, n_codes, n_classes)."""
        return self.model.enc_logits(self.normalize(window))

    def plan(self, m0: torch.Tensor, command: torch.Tensor | None = None, K: int = 8, temperature: float = 1.0,
             gen: torch.Generator | None = None) -> torch.Tensor:
        """Raw states (B, D) [+ raw commands (B, C)] -> best-of-K one-hot codes (B, n_codes, n_classes)."""
        cmd = None
        if self.command_dim > 0:
            if command is None:
                raise ValueError("style model: its prior was trained with a command; pass one")
            cmd = (command - self.cmd_mean) / self.cmd_std
        out = plan_best_of_k(self.model, self.normalize(m0), cmd, K=K, gen=gen, temperature=temperature)
        ar = torch.arange(m0.shape[0], device=m0.device)
        return one_hot(out["codes"][ar, out["choice"]], self.n_classes)

    def decode(self, code: torch.Tensor) -> torch.Tensor:
        """One-hot codes (B, n_codes, n_classes) -> decoded windows (B, T, D), normalized features."""
        return self.model.decode(code)

    def motion_distance(self, window: torch.Tensor, motion: torch.Tensor,
                        feature_weight: torch.Tensor | None = None) -> torch.Tensor:
        """(B,) mean over the T steps of the squared distance between raw windows (B, T, D) and
        normalized windows ``motion`` (B, T, D), each feature group weighted alike (normalized units:
        1 is one data standard deviation divided by the group's ``feature_weights`` factor, the
        weighting the model trained with: ``foot_contact=3`` makes a contact error count 9 times
        what it would unweighted). ``feature_weight`` (D,): another column weighting
        (``group_weight``); None: ``self.feature_weight``."""
        w = self.feature_weight if feature_weight is None else feature_weight
        return ((self.normalize(window) - motion) ** 2 * w).sum(-1).mean(-1)

    def library_motion_distance(self, window: torch.Tensor, feature_weight: torch.Tensor | None = None) -> torch.Tensor:
        """(B, G, M) ``motion_distance`` from raw windows (B, T, D) to every decoded library window.

        Expanded as |x|^2 - 2 x.y + |y|^2 over the weighted features, so the cost is one (B, T*D) x
        (T*D, G*M) product rather than a (B, G*M, T, D) difference tensor (4096 worlds: 0.9 GB)."""
        G, M = self.library_motion.shape[:2]
        col = self.feature_weight if feature_weight is None else feature_weight
        w = (col / self.T).repeat(self.T)  # (T*D,) the mean over steps folded in
        x = self.normalize(window).flatten(1)  # (B, T*D)
        y = self.library_motion.flatten(2).flatten(0, 1)  # (G*M, T*D)
        d = (x * x * w).sum(-1, keepdim=True) - 2 * x @ (y * w).T + (y * y * w).sum(-1)
        return d.clamp_min(0.0).view(-1, G, M)

    def group_weight(self, factors: dict[str, float]) -> torch.Tensor:
        """(D,) ``feature_weight`` with the columns of each named feature group times its factor
        (``{"foot_contact": 3}``: a contact error counts 3 times as much in a motion distance); a
        ValueError names an unknown group or a factor that is not finite and > 0."""
        unknown = sorted(set(factors) - set(self.feature_names))
        if unknown:
            raise ValueError(f"unknown feature group(s) {unknown}; the style model's groups are {self.feature_names}")
        bad = {k: v for k, v in factors.items() if not (math.isfinite(float(v)) and float(v) > 0)}
        if bad:
            raise ValueError(f"expected finite factors > 0, got {bad}")
        scale = torch.ones_like(self.feature_weight)
        for name, factor in factors.items():
            scale[self.feature_slice(name)] = float(factor)
        return self.feature_weight * scale

    def gait_of(self, code: torch.Tensor) -> torch.Tensor:
        """(B,) long: for one-hot codes (B, n_codes, n_classes), the gait whose nearest decoded library
        window is nearest the code's decoded window (a library code: its own gait, at distance 0).

        With go1's style model, the best-of-8 plan's gait found this way is the data's gait for 92 %
        (bound), 99 % (pace) and 100 % (trot) of held-out MIMOC states."""
        decoded = self.decode(code) * self.std + self.mean  # as raw features, which the distance takes
        d = self.library_motion_distance(decoded).masked_fill(self.library_weights[None] <= 0, math.inf)
        return d.min(-1).values.argmin(-1)

    def sample_library(self, gait: torch.Tensor, gen: torch.Generator | None = None) -> torch.Tensor:
        """``gait`` (B,) long indices into ``gait_names`` -> one-hot codes (B, n_codes, n_classes)."""
        # Inverse-CDF draw (elementwise ops only, so it can run inside a captured CUDA graph).
        cdf = self.library_weights[gait].cumsum(-1)  # (B, M)
        u = torch.rand(gait.shape[0], 1, device=gait.device, generator=gen) * cdf[:, -1:]
        pick = (cdf <= u).sum(-1).clamp_max(cdf.shape[1] - 1)  # (B,)
        return one_hot(self.library[gait, pick], self.n_classes)

    def feature_slice(self, name: str) -> slice:
        """Columns of per-step feature ``name`` in a raw (..., D) feature vector."""
        if name not in self.feature_names:
            raise ValueError(f"style model has no feature {name!r}; it has {self.feature_names}")
        i = self.feature_names.index(name)
        start = sum(self.feature_dims[:i])
        return slice(start, start + self.feature_dims[i])

    def gait_index(self, name: str) -> int:
        if name not in self.gait_names:
            raise ValueError(f"style gait {name!r}: expected one of {self.gait_names}")
        return self.gait_names.index(name)
