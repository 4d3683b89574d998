"""Gait classifier on foot-contact patterns, for scoring rollouts of any policy against the MIMOC gaits.

A gait is recognized from how the four feet's contact signals move together over a window, not from
any model's latent: for contacts ``c (B, T, 4)`` (0/1, leg order FR, FL, RR, RL) the features are the
Pearson correlations of the three leg pairings, each averaged over its two pairs,

    diagonal  = mean(corr(FR, RL), corr(FL, RR))     trot:  +1
    lateral   = mean(corr(FR, RR), corr(FL, RL))     pace:  +1
    fore_hind = mean(corr(FR, FL), corr(RR, RL))     bound: +1

The stepping frequency and duty factor are not features on purpose: a trot at another cadence is still a
trot. A window in which some foot neither lifts nor lands is "no gait" (standing, sliding, or three-legged
hopping). ``GaitClassifier.fit`` takes per-gait
contact windows from the reference data: each gait's centroid and per-feature spread in this
feature space, and an acceptance radius (the ``quantile`` of the gait's own windows' distances, in
units of the spread). ``predict`` gives the nearest centroid, or -1 when the window lies outside that
centroid's radius or does not step. Torch in, torch out; runs batched on the device of its input.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

PAIRS = {"diagonal": ((0, 3), (1, 2)), "lateral": ((0, 2), (1, 3)), "fore_hind": ((0, 1), (2, 3))}
FEATURES = tuple(PAIRS)
CLASSIFIER_WINDOW = 50
"""Steps of a classified window: 1 s at 50 Hz, three or more cycles of every MIMOC gait."""


def contact_windows(folder, T: int) -> dict[str, torch.Tensor]:
    """{gait: (N, T, 4) foot contacts} of every T-step window (stride T/4) inside one data piece of the
    ``*.npz`` motion files in ``folder`` (``foot_contact``, ``episode`` and a file-level ``gait``), the
    classifier's fit data."""
    out: dict[str, list] = {}
    for p in sorted(Path(folder).glob("*.npz")):
        with np.load(p) as z:
            c, ep, g = z["foot_contact"], z["episode"], str(z["gait"])
        for e in np.unique(ep):
            ce = c[ep == e]
            for s in range(0, len(ce) - T + 1, T // 4):
                out.setdefault(g, []).append(ce[s : s + T])
    return {g: torch.as_tensor(np.stack(v)) for g, v in out.items()}


def contact_features(contacts: torch.Tensor, dt: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``contacts`` (B, T, 4) 0/1 over time at step ``dt`` s -> (features (B, 3), stepping (B,) bool).

    ``dt`` is kept for the interface (the classifier records its rate); the pairing correlations
    do not depend on it."""
    if contacts.ndim != 3 or contacts.shape[-1] != 4:
        raise ValueError(f"contacts: expected (batch, T, 4) foot contacts, got {tuple(contacts.shape)}")
    c = contacts.float()
    x = c - c.mean(1, keepdim=True)
    var = x.pow(2).sum(1)  # (B, 4)
    feats = []
    for pairs in PAIRS.values():
        corr = [(x[..., i] * x[..., j]).sum(1) / (var[:, i] * var[:, j]).sqrt().clamp_min(1e-6) for i, j in pairs]
        feats.append(0.5 * (corr[0] + corr[1]))
    changes = (c[:, 1:] != c[:, :-1]).float().sum(1)  # (B, 4)
    # Every foot must lift and land at least once for the pairing correlations to mean anything.
    stepping = (changes >= 2).all(-1)
    return torch.stack(feats, -1), stepping


class GaitClassifier:
    def __init__(self, names: list[str], centroids: torch.Tensor, spread: torch.Tensor, radius: torch.Tensor,
                 window: int, dt: float):
        self.names = list(names)
        self.centroids = centroids.float()  # (G, F)
        self.spread = spread.float()  # (F,)
        self.radius = radius.float()  # (G,)
        self.window, self.dt = int(window), float(dt)

    @classmethod
    def fit(cls, windows: dict[str, torch.Tensor], dt: float, quantile: float = 0.99) -> GaitClassifier:
        """``windows`` {gait: contacts (N_g, T, 4)} of the reference data."""
        names = sorted(windows)
        feats = {}
        for g in names:
            f, stepping = contact_features(windows[g], dt)
            if int(stepping.sum()) < 2:
                raise ValueError(f"gait classifier: gait {g!r} has fewer than 2 stepping windows")
            feats[g] = f[stepping]
        allf = torch.cat(list(feats.values()))
        spread = allf.std(0).clamp_min(1e-3)
        centroids = torch.stack([feats[g].mean(0) for g in names])
        radius = torch.stack([torch.quantile(((feats[g] - centroids[i]) / spread).norm(dim=-1), quantile)
                              for i, g in enumerate(names)])
        T = next(iter(windows.values())).shape[1]
        return cls(names, centroids, spread, radius, T, dt)

    def to(self, device) -> GaitClassifier:
        return GaitClassifier(self.names, self.centroids.to(device), self.spread.to(device), self.radius.to(device),
                              self.window, self.dt)

    def predict(self, contacts: torch.Tensor) -> torch.Tensor:
        """(B, T, 4) -> (B,) gait index into ``names``, -1 = not one of them (or not stepping)."""
        f, stepping = contact_features(contacts, self.dt)
        d = ((f[:, None] - self.centroids.to(f.device)[None]) / self.spread.to(f.device)).norm(dim=-1)  # (B, G)
        best = d.argmin(-1)
        inside = d.gather(1, best[:, None]).squeeze(1) <= self.radius.to(f.device)[best]
        return torch.where(stepping & inside, best, torch.full_like(best, -1))

    def classify_rollout(self, contacts: torch.Tensor, hop: int | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Contacts of whole rollouts (R, L, 4) -> (label (R,) majority gait of its windows or -1,
        share (R, G) fraction of its windows classified as each gait)."""
        R, L, _ = contacts.shape
        if L < self.window:
            raise ValueError(f"rollout of {L} steps is shorter than the classifier window ({self.window})")
        hop = hop or max(1, self.window // 4)
        w = contacts.unfold(1, self.window, hop).permute(0, 1, 3, 2)  # (R, nW, T, 4)
        nW = w.shape[1]
        pred = self.predict(w.reshape(R * nW, self.window, 4)).view(R, nW)
        share = torch.stack([(pred == g).float().mean(1) for g in range(len(self.names))], -1)
        top = share.max(-1)
        label = torch.where(top.values > 0.5, top.indices, torch.full_like(top.indices, -1))
        return label, share

    def to_dict(self) -> dict:
        return {"names": self.names, "centroids": self.centroids.tolist(), "spread": self.spread.tolist(),
                "radius": self.radius.tolist(), "window": self.window, "dt": self.dt, "features": list(FEATURES)}

    @classmethod
    def from_dict(cls, d: dict) -> GaitClassifier:
        t = lambda v: torch.tensor(v, dtype=torch.float32)
        return cls(d["names"], t(d["centroids"]), t(d["spread"]), t(d["radius"]), d["window"], d["dt"])

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path) -> GaitClassifier:
        return cls.from_dict(json.loads(Path(path).read_text()))
