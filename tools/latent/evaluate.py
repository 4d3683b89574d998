"""Evaluation of a checkpoint folder: reconstruction, codebook use, gait separation, prior agreement, planner.

All errors are in normalized units (per-dimension z-scores of the training set) unless named ``*_raw``.
Gait labels are used here only; no model ever sees them.

- ``recon_mse``: deterministic encode-decode MSE; ``recon_rmse_raw/<feature>``: RMSE in the data's units.
- ``perplexity`` / ``dead_codes`` (discrete models): VQ over all tokens of the shared codebook; categorical
  VAE per categorical slot (mean perplexity, total unused (slot, class) pairs).
- ``nmi`` / ``ari``: k-means (k = number of gaits) on the latent embedding vs gait labels; discrete models
  also ``nmi_codes``: the full code tuple as the cluster id. ``purity_over`` / ``nmi_over``: k-means with
  4 clusters per gait (gait purity of the latent's finer clusters); ``linear_probe_acc``: accuracy of a
  ridge linear classifier fit on the training windows' embeddings (labels used only by this probe).
- ``prior_agreement`` (categorical prior): fraction of slots where the prior's argmax equals the encoder's;
  ``prior_code_mse``: MSE between encoder one-hots and prior samples (the training term).
- planner (categorical prior): ``plan_err_best_of_k`` / ``plan_err_single``: RMSE of frames 1..T-1 of the
  chosen plan vs the true future (K samples vs one); ``plan_err_oracle``: best of the K against the truth;
  ``ood_rate_best_of_k`` / ``ood_rate_single``: fraction of chosen plans farther from every real training
  window than the ``ood_quantile`` of real held-out windows are (motion-level OOD);
  ``mismatch_rate_best_of_k`` / ``mismatch_rate_single``: fraction of chosen plans whose decoded m_0 is
  farther from the current state than the ``ood_quantile`` of the encoder-decoder's own m_0 error
  (state-conditional OOD: a plan that does not continue from here); ``distinct_codes`` / ``plan_spread``: mean
  number of distinct code tuples and mean pairwise RMS distance among the K plans of one state. Planner
  metrics are at ``plan_temperature`` and, suffixed ``_hot``, at the flatter ``plan_temperature_hot``
  (prior logits / temperature: more diverse samples, where best-of-K must filter out the bad ones).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from .config import DEFAULTS
from .data import WindowDataset
from .metrics import ari, kmeans, linear_probe_accuracy, nearest_distance, nmi, perplexity, purity
from .planner import plan
from .train import load_checkpoint, load_data, make_datasets, resolve_device


def _eval_dataset(cfg, norm, data, device):
    if data:
        eps = load_data({**cfg, "features": ",".join(norm.feature_names)}, data)
        return WindowDataset(eps, cfg["window"], norm, cfg["stride"], device), "data"
    ds_tr, ds_va, _ = make_datasets(cfg, device)
    return (ds_va, "val split") if ds_va is not None else (ds_tr, "train split")


def _reference(cfg, device, ds_eval):
    """Real windows a plan is compared with for OOD: the training windows when available, else half the eval set."""
    try:
        return make_datasets(cfg, device)[0].all(cfg["eval_windows"], seed=1)["x"]
    except (ValueError, OSError):
        x = ds_eval.all(cfg["eval_windows"], seed=1)["x"]
        return x[: len(x) // 2]


@torch.no_grad()
def evaluate(ckpt, data: str | None = None, out=None, overrides: dict | None = None, log=None, plots: bool = True) -> dict:
    """Metrics of a trained motion model on ``data`` (or its config's evaluation set), written to
    ``OUT/metrics.json`` (default ``CKPT/eval``) with plots beside them: reconstruction, codebook use,
    gait clusters of the latent and, for a model with a prior, the best-of-K planner."""
    log = log or (lambda m: None)
    device = resolve_device((overrides or {}).get("device", "auto"))
    model, cfg, norm = load_checkpoint(ckpt, device)
    cfg = {**DEFAULTS, **cfg, **(overrides or {})}  # defaults fill keys newer than the checkpoint
    if cfg.get("threads", 0) > 0:
        torch.set_num_threads(int(cfg["threads"]))
    out = Path(out or Path(ckpt) / "eval")
    out.mkdir(parents=True, exist_ok=True)
    ds, which = _eval_dataset(cfg, norm, data, device)
    b = ds.all(cfg["eval_windows"])
    x, labels, cmd = b["x"], b["label"].cpu().numpy(), b.get("command")
    log(f"evaluating {cfg['model']} on {len(x)} windows ({which})")
    m: dict = {"model": cfg["model"], "n_windows": int(len(x))}
    rec = model.reconstruct(x)
    m |= _reconstruction_metrics(x, rec, norm)
    codes = model.codes(x)
    c = None if codes is None else codes.cpu().numpy()
    if c is not None:
        m |= _code_metrics(c, model, cfg)
    emb = model.embed(x)
    known = labels >= 0
    cluster_metrics, clusters = _cluster_metrics(model, cfg, ds, emb, labels, known, c, device)
    m |= cluster_metrics
    plan_view = None
    if getattr(model, "has_prior", False) and cfg.get("prior_weight", 0) > 0:
        plan_metrics, plan_view = _plan_metrics(model, cfg, ds, x, rec, cmd, device)
        m |= plan_metrics
    (out / "metrics.json").write_text(json.dumps(m, indent=1))
    if plots:
        _plots(ckpt, out, emb, labels, ds, clusters, known, x, rec, norm, plan_view, log)
    log(f"wrote {out / 'metrics.json'}")
    return m


def _reconstruction_metrics(x, rec, norm) -> dict:
    m = {"recon_mse": torch.nn.functional.mse_loss(rec, x).item()}
    err_raw = norm.denormalize(rec) - norm.denormalize(x)
    for name, sl in norm.slices().items():
        m[f"recon_rmse_raw/{name}"] = err_raw[..., sl].pow(2).mean().sqrt().item()
    return m


def _code_metrics(c: np.ndarray, model, cfg) -> dict:
    m = {}
    if cfg["model"] == "vqvae":
        m["perplexity"], m["dead_codes"] = perplexity(c, model.n_choices)
    else:
        per = [perplexity(c[:, j], model.n_choices) for j in range(c.shape[1])]
        m["perplexity"] = float(np.mean([p for p, _ in per]))
        m["dead_codes"] = int(sum(d for _, d in per))
    m["n_code_choices"] = int(model.n_choices * (1 if cfg["model"] == "vqvae" else c.shape[1]))
    return m


def _cluster_metrics(model, cfg, ds, emb, labels, known, c, device) -> tuple[dict, np.ndarray | None]:
    """How well the latent separates the gaits (with two or more labelled gaits), and its clusters."""
    n_gaits = len(np.unique(labels[known]))
    if n_gaits < 2:
        return {}, None
    m = {}
    known_emb = emb[torch.as_tensor(known, device=emb.device)]
    clusters = kmeans(known_emb, n_gaits, seed=cfg["seed"])
    m["nmi"], m["ari"] = nmi(labels[known], clusters), ari(labels[known], clusters)
    # Over-clustering (4 clusters per gait): are the latent's natural clusters gait-pure even when
    # each gait spreads over several (phase, speed) clusters? And a linear probe fit on the training
    # windows' embeddings: is the gait linearly decodable from the latent at all?
    over = kmeans(known_emb, 4 * n_gaits, seed=cfg["seed"])
    m["purity_over"], m["nmi_over"] = purity(labels[known], over), nmi(labels[known], over)
    try:
        ds_train = make_datasets(cfg, device)[0]
        tr = ds_train.all(cfg["eval_windows"], seed=2)
        ok = tr["label"] >= 0
        # Label ids must mean the same gaits in both sets.
        if ds_train.label_names == ds.label_names and len(np.unique(tr["label"][ok].cpu().numpy())) >= 2:
            m["linear_probe_acc"] = linear_probe_accuracy(model.embed(tr["x"][ok]), tr["label"][ok].cpu().numpy(),
                                                          known_emb, labels[known])
    except (ValueError, OSError):
        pass
    if c is not None:
        tuples = np.unique(c[known], axis=0, return_inverse=True)[1].ravel()
        m["nmi_codes"] = nmi(labels[known], tuples)
        m["n_code_tuples_used"] = int(tuples.max() + 1)
    return m, clusters


def _plan_metrics(model, cfg, ds, x, rec, cmd, device) -> tuple[dict, dict | None]:
    """The prior against the encoder, and the best-of-K planner against single samples."""
    m = {}
    gen = torch.Generator(device=device).manual_seed(cfg["seed"])
    q_logits = model.enc_logits(x)
    p_logits = model.prior_logits(x[:, 0], cmd)
    m["prior_agreement"] = (q_logits.argmax(-1) == p_logits.argmax(-1)).float().mean().item()
    z_p = model.sample_prior(x[:, 0], cmd, gen=gen)
    m["prior_code_mse"] = torch.nn.functional.mse_loss(z_p, model.one_hot(q_logits)).item()

    n = min(cfg["plan_states"], len(x))
    sel = torch.randperm(len(x), generator=torch.Generator().manual_seed(cfg["seed"]))[:n].to(device)
    xs, cs = x[sel], None if cmd is None else cmd[sel]
    K = int(cfg["K"])
    ref = _reference(cfg, device, ds)
    thr = torch.quantile(nearest_distance(xs, ref), cfg["ood_quantile"]).item()
    m["ood_threshold"], m["K"] = thr, K
    rec_start = (rec[:, 0] - x[:, 0]).pow(2).mean(-1).sqrt()
    m["mismatch_threshold"] = mthr = torch.quantile(rec_start, cfg["ood_quantile"]).item()
    temps = [("", cfg.get("plan_temperature", 1.0))]
    if cfg.get("plan_temperature_hot", 0) > 0:
        temps.append(("_hot", cfg["plan_temperature_hot"]))
    plan_view = None
    for sfx, temp in temps:
        best = plan(model, xs[:, 0], cs, K=K, gen=gen, temperature=temp)
        single = plan(model, xs[:, 0], cs, K=1, gen=gen, temperature=temp)
        m |= _plan_figures(sfx, temp, best, single, xs, ref, thr, mthr, K, n)
        if plan_view is None or sfx == "_hot":  # show the more diverse set when there is one
            flat = best["candidates"].flatten(2)
            i = int(torch.argmax((torch.cdist(flat, flat) / flat.shape[-1] ** 0.5).mean((1, 2))))
            plan_view = {"candidates": best["candidates"][i], "choice": int(best["choice"][i]), "truth": xs[i],
                         "temperature": float(temp)}
    return m, plan_view


def _plan_figures(sfx, temp, best, single, xs, ref, thr, mthr, K, n) -> dict:
    m = {}
    fut = lambda p: (p[:, 1:] - xs[:, 1:]).pow(2).mean((1, 2)).sqrt()  # noqa: E731
    best_start = best["start_err"].gather(1, best["choice"][:, None]).sqrt()
    m[f"plan_temperature{sfx}"] = float(temp)
    m[f"plan_err_best_of_k{sfx}"] = fut(best["plan"]).mean().item()
    m[f"plan_err_single{sfx}"] = fut(single["plan"]).mean().item()
    cand_err = (best["candidates"][:, :, 1:] - xs[:, None, 1:]).pow(2).mean((2, 3)).sqrt()
    m[f"plan_err_oracle{sfx}"] = cand_err.min(1).values.mean().item()
    m[f"plan_start_err_best_of_k{sfx}"] = best_start.mean().item()
    m[f"plan_start_err_single{sfx}"] = single["start_err"].sqrt().mean().item()
    m[f"ood_rate_best_of_k{sfx}"] = (nearest_distance(best["plan"], ref) > thr).float().mean().item()
    m[f"ood_rate_single{sfx}"] = (nearest_distance(single["plan"], ref) > thr).float().mean().item()
    m[f"mismatch_rate_best_of_k{sfx}"] = (best_start > mthr).float().mean().item()
    m[f"mismatch_rate_single{sfx}"] = (single["start_err"].sqrt() > mthr).float().mean().item()
    m[f"distinct_codes{sfx}"] = float(np.mean([len(torch.unique(best["codes"][i], dim=0)) for i in range(n)]))
    flat = best["candidates"].flatten(2)
    pd = torch.cdist(flat, flat) / flat.shape[-1] ** 0.5
    m[f"plan_spread{sfx}"] = (pd.sum((1, 2)) / max(K * (K - 1), 1)).mean().item()
    return m


def _plots(ckpt, out, emb, labels, ds, clusters, known, x, rec, norm, plan_view, log) -> None:
    from . import plots as P

    paths = {"latent_clusters": P.latent_clusters(emb, labels, ds.label_names, out / "latent_clusters.png", clusters, known)}
    paths["reconstruction"] = P.reconstruction(x[0], rec[0], norm, out / "reconstruction.png")
    if plan_view is not None:
        paths["decoded_plans"] = P.decoded_plans(plan_view, norm, out / "decoded_plans.png")
    hist = Path(ckpt) / "history.json"
    if hist.exists():
        paths["losses"] = P.losses(json.loads(hist.read_text()), out / "losses.png")
    log("plots: " + ", ".join(str(p) for p in paths.values()))
