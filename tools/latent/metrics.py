"""Metrics without extra dependencies: perplexity/dead codes, k-means, NMI and ARI (numpy/torch)."""

from __future__ import annotations

import numpy as np
import torch


def perplexity(codes: np.ndarray, n: int) -> tuple[float, int]:
    """exp(entropy) of the code histogram over ``n`` possible codes, and how many of them are never used."""
    counts = np.bincount(np.asarray(codes).ravel(), minlength=n).astype(float)
    p = counts / max(counts.sum(), 1.0)
    nz = p[p > 0]
    return float(np.exp(-(nz * np.log(nz)).sum())), int((counts == 0).sum())


def _contingency(a, b):
    _, ai = np.unique(a, return_inverse=True)
    _, bi = np.unique(b, return_inverse=True)
    m = np.zeros((ai.max() + 1, bi.max() + 1))
    np.add.at(m, (ai, bi), 1)
    return m


def nmi(labels, clusters) -> float:
    """Normalized mutual information (arithmetic-mean normalization, as scikit-learn's default)."""
    m = _contingency(labels, clusters)
    n = m.sum()
    pa, pb, pab = m.sum(1) / n, m.sum(0) / n, m / n
    h = lambda p: -(p[p > 0] * np.log(p[p > 0])).sum()
    nzm = pab > 0
    mi = (pab[nzm] * np.log(pab[nzm] / np.outer(pa, pb)[nzm])).sum()
    ha, hb = h(pa), h(pb)
    if ha == 0 and hb == 0:
        return 1.0
    denom = 0.5 * (ha + hb)
    return float(max(0.0, mi / denom)) if denom > 0 else 0.0


def ari(labels, clusters) -> float:
    """Adjusted Rand index."""
    m = _contingency(labels, clusters)
    c2 = lambda x: x * (x - 1) / 2
    n = m.sum()
    sum_ij, sa, sb = c2(m).sum(), c2(m.sum(1)).sum(), c2(m.sum(0)).sum()
    expected = sa * sb / c2(n) if n > 1 else 0.0
    maxi = 0.5 * (sa + sb)
    if maxi == expected:
        return 1.0
    return float((sum_ij - expected) / (maxi - expected))


def kmeans(x: torch.Tensor, k: int, iters: int = 50, restarts: int = 4, seed: int = 0) -> np.ndarray:
    """Cluster ids (N,) by k-means++ initialised Lloyd iterations; the best of ``restarts`` by inertia."""
    x = x.float()
    g = torch.Generator(device="cpu").manual_seed(seed)
    best, best_inertia = None, float("inf")
    for _ in range(restarts):
        c = x[torch.randint(len(x), (1,), generator=g)]
        for _ in range(1, k):
            d = torch.cdist(x, c).min(1).values.pow(2)
            p = (d / d.sum()).cpu() if d.sum() > 0 else torch.full((len(x),), 1.0 / len(x))
            c = torch.cat([c, x[torch.multinomial(p, 1, generator=g).to(x.device)]])
        for _ in range(iters):
            a = torch.cdist(x, c).argmin(1)
            newc = torch.stack([x[a == j].mean(0) if (a == j).any() else c[j] for j in range(k)])
            if torch.allclose(newc, c):
                break
            c = newc
        d = torch.cdist(x, c)
        a = d.argmin(1)
        inertia = d.min(1).values.pow(2).sum().item()
        if inertia < best_inertia:
            best, best_inertia = a, inertia
    return best.cpu().numpy()


def nearest_distance(q: torch.Tensor, ref: torch.Tensor, chunk: int = 1024) -> torch.Tensor:
    """RMS distance (per element) of each row of ``q`` (N,...) to its nearest row of ``ref`` (M,...)."""
    q, ref = q.flatten(1), ref.flatten(1)
    out = [torch.cdist(q[i:i + chunk], ref).min(1).values for i in range(0, len(q), chunk)]
    return torch.cat(out) / q.shape[1] ** 0.5


def purity(labels, clusters) -> float:
    """Share of points whose cluster's majority label is their own label (1 = every cluster is pure)."""
    labels, clusters = np.asarray(labels), np.asarray(clusters)
    hit = 0
    for c in np.unique(clusters):
        hit += np.bincount(labels[clusters == c]).max()
    return float(hit / max(len(labels), 1))


def linear_probe_accuracy(x_train: torch.Tensor, y_train, x_test: torch.Tensor, y_test, ridge: float = 1e-2) -> float:
    """Accuracy of a ridge-regression one-vs-rest linear classifier fit on (x_train, y_train) and
    scored on (x_test, y_test): how linearly decodable the labels are from an embedding."""
    y_train, y_test = np.asarray(y_train), np.asarray(y_test)
    mu, sd = x_train.mean(0), x_train.std(0).clamp_min(1e-6)
    a = torch.cat([(x_train - mu) / sd, torch.ones(len(x_train), 1, dtype=x_train.dtype, device=x_train.device)], 1).double()
    n_cls = int(max(y_train.max(), y_test.max())) + 1
    t = torch.as_tensor(np.eye(n_cls)[y_train], dtype=torch.float64, device=a.device)
    w = torch.linalg.solve(a.T @ a + ridge * len(a) * torch.eye(a.shape[1], dtype=a.dtype, device=a.device), a.T @ t)
    b = torch.cat([(x_test - mu) / sd, torch.ones(len(x_test), 1, dtype=x_test.dtype, device=x_test.device)], 1).double()
    pred = (b @ w).argmax(1).cpu().numpy()
    return float((pred == y_test).mean())
