"""Gap metrics between recorded and simulated data, and the noise floor.

* ``noise_sigma``: white sensor noise of a recorded signal from its 4th differences (robust MAD),
  which the smooth motion of a 500 Hz signal barely contributes to.
* Aligned gap (the headline metric): every replayed segment starts from the recorded state, so
  sim and real are compared sample by sample over the segment. Per channel (signal x joint) the
  excess normalized squared error ``e = mean((sim - real)^2) / sigma^2 - 1`` is zero for a perfect
  model whatever the noise (the simulator is noise-free), and is a Gaussian log-likelihood ratio
  per sample. The gap is ``sqrt(max(mean over signals of mean over channels of e, 0))``: the RMS
  model error in units of the sensor noise.
* Distributional gaps that need no time alignment: Wasserstein-1 per signal and joint (sorted
  samples), sliced Wasserstein-1 on per-joint feature vectors (q, qd, tau, command error), and the
  maximum mean discrepancy (MMD) on the same per-joint vectors and on multi-joint windows.
* MMD: squared MMD with the Gaussian kernel ``k(x, y) = exp(-|x - y|^2 / (2 h^2))``, unbiased
  U-statistic estimator (it is zero in expectation for equal distributions, so it can be slightly
  negative). Bandwidth rule: ``h`` is the median pairwise Euclidean distance within the recorded
  sample (the median heuristic), computed once from the real data so that every model is measured
  with the same kernel. Features are standardized by the recorded sample's standard deviation.
* Noise floor: bootstrap over segments.
"""

from __future__ import annotations

import numpy as np

SIGNALS = ("q", "qd", "tau")
FLOATING_SIGNALS = ("base_pos", "gyro")
CONTRACT_NAME = {"q": "joint_position", "qd": "joint_velocity", "tau": "joint_effort",
                 "base_pos": "base_position", "gyro": "imu_angular_velocity"}
SIGMA_MIN = {"q": 1e-4, "qd": 3e-3, "tau": 1e-2, "base_pos": 2e-4, "gyro": 1e-3}
# Floating-base signals drift over a segment even for a good model; their channels count with a
# smaller weight so the joints stay in charge of the fit.
SIGNAL_WEIGHT = {"q": 1.0, "qd": 1.0, "tau": 1.0, "base_pos": 0.25, "gyro": 0.25}


def noise_sigma(x: np.ndarray, name: str = "q") -> np.ndarray:
    """(C,) white-noise standard deviation of each column of ``x`` (N, C) (NaN rows skipped)."""
    x = x[np.isfinite(x).all(axis=1)]
    if len(x) < 10:
        return np.full(x.shape[1], SIGMA_MIN[name])
    d4 = x[:-4] - 4 * x[1:-3] + 6 * x[2:-2] - 4 * x[3:-1] + x[4:]
    mad = np.median(np.abs(d4 - np.median(d4, axis=0)), axis=0)
    return np.maximum(1.4826 * mad / np.sqrt(70.0), SIGMA_MIN[name])


class Real:
    """Recorded traces of a list of segments, on the physics grid, with per-channel noise."""

    def __init__(self, trials, segments, signals, sigma: dict[str, np.ndarray], burn_in: int):
        self.signals = signals
        self.segments = segments
        L = segments[0].length if segments else 0
        self.data: dict[str, np.ndarray] = {}
        for key in signals:
            src = "base_meas" if key == "base_pos" else key
            arr = np.stack([getattr(trials[s.trial], src)[s.start : s.start + L] for s in segments])
            arr[:, :burn_in] = np.nan
            self.data[key] = arr  # (S, L, C)
        self.sigma = sigma
        self.mask = {k: np.isfinite(v) for k, v in self.data.items()}
        self.count = {k: m.sum(axis=1) for k, m in self.mask.items()}  # (S, C)


def ssr(sim: dict, real: Real, seg_index: np.ndarray) -> dict[str, np.ndarray]:
    """Per item (model x segment) and channel: sum of squared residual / sigma^2, (N, C) each."""
    out = {}
    for key in real.signals:
        s = sim[key].detach().cpu().numpy().astype(np.float64)
        r = real.data[key][seg_index]
        d = np.where(real.mask[key][seg_index], s - np.nan_to_num(r), 0.0)
        v = (d**2).sum(axis=1) / real.sigma[key] ** 2
        v[~np.isfinite(v)] = 1e12  # a diverged world is as bad as it gets
        out[key] = v
    return out


def excess(ssr_m: dict, real: Real, seg_sel: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per channel excess ``e`` of one model from its per-segment ssr (S, C) (optionally on a
    resample ``seg_sel`` of the segments)."""
    out = {}
    for key, v in ssr_m.items():
        cnt = real.count[key]
        if seg_sel is not None:
            v, cnt = v[seg_sel], cnt[seg_sel]
        out[key] = v.sum(axis=0) / np.maximum(cnt.sum(axis=0), 1) - 1.0
    return out


def gap2(e: dict[str, np.ndarray]) -> float:
    """Squared gap: weighted mean over signals of the mean channel excess (can be < 0 by noise)."""
    w = np.array([SIGNAL_WEIGHT[k] for k in e])
    return float(sum(SIGNAL_WEIGHT[k] * np.mean(v) for k, v in e.items()) / w.sum())


def gap(e: dict[str, np.ndarray]) -> float:
    return float(np.sqrt(max(gap2(e), 0.0)))


def joint_gap2(e: dict[str, np.ndarray]) -> np.ndarray:
    """(J,) squared gap of each joint over its joint signals."""
    return np.mean([e[k] for k in SIGNALS], axis=0)


def bootstrap_gaps(ssr_models: list[dict], real: Real, n: int = 200, seed: int = 0) -> np.ndarray:
    """(n, M) gaps of M models on segment resamples (the same resample for every model)."""
    rng = np.random.default_rng(seed)
    S = len(real.segments)
    out = np.empty((n, len(ssr_models)))
    for b in range(n):
        sel = rng.integers(0, S, S)
        for m, s in enumerate(ssr_models):
            out[b, m] = gap(excess(s, real, sel))
    return out


# -- distributional ---------------------------------------------------------------------------
def wasserstein1(a: np.ndarray, b: np.ndarray, n_quantiles: int = 512) -> float:
    """W1 between two 1-D samples, via their quantile functions."""
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(a) == 0 or len(b) == 0:
        return float("nan")
    qs = (np.arange(n_quantiles) + 0.5) / n_quantiles
    return float(np.mean(np.abs(np.quantile(a, qs) - np.quantile(b, qs))))


def sliced_wasserstein(x: np.ndarray, y: np.ndarray, n_proj: int = 64, seed: int = 0) -> float:
    """Sliced W1 between point clouds x (N, D) and y (M, D)."""
    x, y = x[np.isfinite(x).all(1)], y[np.isfinite(y).all(1)]
    if len(x) == 0 or len(y) == 0:
        return float("nan")
    rng = np.random.default_rng(seed)
    th = rng.normal(size=(x.shape[1], n_proj))
    th /= np.linalg.norm(th, axis=0, keepdims=True)
    return float(np.mean([wasserstein1(x @ th[:, i], y @ th[:, i], 256) for i in range(n_proj)]))


def median_bandwidth(x: np.ndarray, max_points: int = 1000) -> float:
    """Median heuristic: median pairwise Euclidean distance within ``x`` (N, D) (evenly
    subsampled to ``max_points``); 1.0 for a degenerate sample."""
    x = x[np.isfinite(x).all(1)]
    x = x[np.round(np.linspace(0, len(x) - 1, min(len(x), max_points))).astype(int)] if len(x) else x
    if len(x) < 2:
        return 1.0
    d2 = _sq_dists(x, x)[np.triu_indices(len(x), 1)]
    h = float(np.sqrt(np.median(d2)))
    return h if h > 0 and np.isfinite(h) else 1.0


def _sq_dists(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(N, M) squared Euclidean distances between the rows of x (N, D) and y (M, D)."""
    d2 = (x * x).sum(1)[:, None] + (y * y).sum(1)[None, :] - 2.0 * x @ y.T
    return np.maximum(d2, 0.0)


def mmd2_unbiased(x: np.ndarray, y: np.ndarray, bandwidth: float) -> float:
    """Unbiased squared MMD between samples x (N, D) and y (M, D) with the Gaussian kernel of
    bandwidth ``bandwidth`` (same units as x): the means of k over distinct pairs within x and
    within y minus twice the mean of k across. Rows with a non-finite entry are dropped; NaN when
    either sample has fewer than 2 rows."""
    x, y = x[np.isfinite(x).all(1)], y[np.isfinite(y).all(1)]
    n, m = len(x), len(y)
    if n < 2 or m < 2:
        return float("nan")
    g = -0.5 / bandwidth**2
    kxx, kyy, kxy = np.exp(g * _sq_dists(x, x)), np.exp(g * _sq_dists(y, y)), np.exp(g * _sq_dists(x, y))
    within_x = (kxx.sum() - np.trace(kxx)) / (n * (n - 1))
    within_y = (kyy.sum() - np.trace(kyy)) / (m * (m - 1))
    return float(within_x + within_y - 2.0 * kxy.mean())


def mmd2_standardized(real: np.ndarray, sim: np.ndarray, max_points: int = 400) -> float:
    """Squared MMD between sim (N, D) and real (N, D) after standardizing both by the real
    sample's per-column std, with the median-heuristic bandwidth of the real sample; both are
    evenly subsampled to ``max_points`` rows (the estimator is O(N^2))."""
    keep = np.isfinite(real).all(1) & np.isfinite(sim).all(1)
    real, sim = real[keep], sim[keep]
    if len(real) < 2:
        return float("nan")
    pick = np.round(np.linspace(0, len(real) - 1, min(len(real), max_points))).astype(int)
    sd = real.std(axis=0) + 1e-9
    r, s = real[pick] / sd, sim[pick] / sd
    return mmd2_unbiased(r, s, median_bandwidth(r))


WINDOW_STEPS = 10  # physics steps (20 ms at 500 Hz) between the two ends of a transition window


def transition_windows(data: dict[str, np.ndarray], mask: np.ndarray, stride: int = 25) -> np.ndarray:
    """(N, 2 * 3 * J) multi-joint windows: (q, qd, tau) of every joint at step k and at
    k + ``WINDOW_STEPS``, for k every ``stride`` steps of every segment; ``data[key]`` (S, L, J),
    ``mask`` (S, L) where the recorded sample exists (others dropped)."""
    L = mask.shape[1]
    ks = np.arange(0, L - WINDOW_STEPS, stride)
    ok = mask[:, ks] & mask[:, ks + WINDOW_STEPS]  # (S, K)
    parts = [data[key][:, ks + d] for d in (0, WINDOW_STEPS) for key in SIGNALS]  # each (S, K, J)
    return np.concatenate(parts, axis=-1)[ok]


def distributional(sim: dict, real: Real, seg_index: np.ndarray, cmd_q: np.ndarray) -> dict:
    """W1 per signal and joint (in noise units), per-joint sliced W1 and squared MMD on
    standardized (q, qd, tau, q_cmd - q), and the squared MMD of multi-joint transition windows
    (``transition_windows``), for one model's replay of ``seg_index`` (sampled where real is)."""
    w1 = {}
    feats_r, feats_s = [], []
    for key in SIGNALS:
        s = sim[key].detach().cpu().numpy()
        r = real.data[key][seg_index]
        m = real.mask[key][seg_index]
        C = r.shape[-1]
        w1[key] = np.array([wasserstein1(r[..., c][m[..., c]], s[..., c][m[..., c]]) for c in range(C)]) / real.sigma[key]
        feats_r.append(np.where(m, r, np.nan))
        feats_s.append(np.where(m, s, np.nan))
    J = feats_r[0].shape[-1]
    sw, mmd = np.zeros(J), np.zeros(J)
    for j in range(J):
        fr = np.stack([f[..., j].ravel() for f in feats_r] + [(cmd_q[..., j] - feats_r[0][..., j]).ravel()], 1)
        fs = np.stack([f[..., j].ravel() for f in feats_s] + [(cmd_q[..., j] - feats_s[0][..., j]).ravel()], 1)
        sd = np.nanstd(fr, axis=0) + 1e-9
        sw[j] = sliced_wasserstein(fr[::4] / sd, fs[::4] / sd, n_proj=16, seed=j)
        mmd[j] = mmd2_standardized(fr, fs)
    m = np.isfinite(feats_r[0]).all(-1) & np.isfinite(feats_r[1]).all(-1) & np.isfinite(feats_r[2]).all(-1)
    win_r = transition_windows(dict(zip(SIGNALS, feats_r)), m)
    win_s = transition_windows(dict(zip(SIGNALS, feats_s)), m)
    return {"w1": w1, "sliced_w1": sw, "mmd2": mmd, "window_mmd2": mmd2_standardized(win_r, win_s)}
