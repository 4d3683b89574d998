"""Matplotlib (Agg) figures: latent clusters, decoded plans, a reconstruction, loss curves."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402


def _pca2(x: torch.Tensor) -> np.ndarray:
    x = x.float().cpu()
    x = x - x.mean(0)
    if x.shape[1] == 1:
        return torch.cat([x, torch.zeros_like(x)], 1).numpy()
    _, _, v = torch.pca_lowrank(x, q=min(2, x.shape[1]), center=False)
    return (x @ v[:, :2]).numpy()


def latent_clusters(emb, labels, names, path, clusters=None, known=None):
    """2D PCA of the embedding, coloured by the (never seen) gait label, and by k-means cluster if given."""
    z = _pca2(emb)
    ncol = 2 if clusters is not None else 1
    fig, axs = plt.subplots(1, ncol, figsize=(5 * ncol, 4.2), squeeze=False)
    jitter = np.random.default_rng(0).normal(0, 0.02 * (z.std() + 1e-9), z.shape)
    z = z + jitter  # discrete codes overlap exactly
    ax = axs[0, 0]
    for g in np.unique(labels):
        sel = labels == g
        ax.scatter(z[sel, 0], z[sel, 1], s=4, alpha=0.5, label=names[g] if 0 <= g < len(names) else "unknown")
    ax.set_title("latent (PCA), by gait label")
    ax.legend(markerscale=3, fontsize=8)
    if clusters is not None:
        ax = axs[0, 1]
        zk = z[known]
        ax.scatter(zk[:, 0], zk[:, 1], s=4, alpha=0.5, c=clusters, cmap="tab10")
        ax.set_title("k-means clusters")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pick_dims(norm, n=3):
    sl = norm.slices()
    first = sl.get("joint_pos", next(iter(sl.values())))
    dims = list(range(first.start, min(first.stop, first.start + n)))
    labels = [f"{[k for k, s in sl.items() if s.start <= d < s.stop][0]}[{d - [s for s in sl.values() if s.start <= d < s.stop][0].start}]" for d in dims]
    return dims, labels


def decoded_plans(view, norm, path):
    """K decoded plans from one state (grey), the chosen one (red) and the true future (black)."""
    cand = norm.denormalize(view["candidates"]).cpu().numpy()  # (K,T,D)
    truth = norm.denormalize(view["truth"]).cpu().numpy()
    dims, names = _pick_dims(norm)
    fig, axs = plt.subplots(1, len(dims), figsize=(4 * len(dims), 3.2), squeeze=False)
    for ax, d, nm in zip(axs[0], dims, names):
        for k in range(len(cand)):
            ax.plot(cand[k, :, d], color="0.6", lw=0.8, alpha=0.7)
        ax.plot(cand[view["choice"], :, d], color="C3", lw=2, label="chosen (best of K)")
        ax.plot(truth[:, d], "k--", lw=1.5, label="true future")
        ax.set_title(nm)
        ax.set_xlabel("step")
    axs[0, 0].legend(fontsize=8)
    fig.suptitle(f"{len(cand)} prior samples decoded from one state (prior temperature {view.get('temperature', 1.0):g})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def reconstruction(x, rec, norm, path):
    x, rec = norm.denormalize(x).cpu().numpy(), norm.denormalize(rec).cpu().numpy()
    dims, names = _pick_dims(norm)
    fig, axs = plt.subplots(1, len(dims), figsize=(4 * len(dims), 3.2), squeeze=False)
    for ax, d, nm in zip(axs[0], dims, names):
        ax.plot(x[:, d], "k", label="data")
        ax.plot(rec[:, d], "C0--", label="reconstruction")
        ax.set_title(nm)
    axs[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def losses(history, path):
    keys = [k for k in history[0] if k not in ("step",) and all(k in h for h in history)]
    steps = [h["step"] for h in history]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k in keys:
        v = np.array([h[k] for h in history])
        if np.all(v > 0):
            ax.semilogy(steps, v, label=k)
    ax.set_xlabel("step")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
