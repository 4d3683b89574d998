"""Open world: the torque the model still misses, and a sparse physical law for it.

* Torque residual (fixed base): the recorded motion is run through the model's inverse dynamics
  (MuJoCo ``mj_inverse`` with the constraints off, the model's joint damping and armature of the
  current model) on Savitzky-Golay smoothed joint angles, velocities and accelerations. What the
  joint needed minus what the motor delivered (the logged effort) minus the model's dry friction
  is the joint torque the model lacks: ``r = qfrc_inverse - tau + frictionloss * sign(qd)``, on
  samples faster than ``MIN_SPEED`` (slower, the dry friction is anywhere in its band).
* Sparse fit: orthogonal matching pursuit of ``r`` over the terms of
  ``legged_lab.effects.correction`` (position about the default pose, velocity, smoothed velocity
  sign, motor torque, |torque| * sign(velocity), velocity * |velocity|, constant) on the fit
  samples; the number of terms (0 to ``MAX_TERMS``) is the one with the least mean squared error
  on the holdout samples, taking the smaller number unless one more term lowers it by
  ``MIN_TERM_GAIN`` of the residual's mean square.

The caller (``diagnose``) then replays the holdout with the fitted law and accepts it only when it
passes the same holdout test as a library effect.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.signal import savgol_filter

from legged_lab.effects import N_TERMS, TERMS, correction_features

MIN_SPEED = 0.15      # rad/s: slower samples are left out of the torque residual
SMOOTH_S = 0.04       # s: Savitzky-Golay window (quadratic) of the inverse dynamics' inputs
MAX_TERMS = 3         # a discovered law has at most this many terms per joint
MIN_TERM_GAIN = 0.02  # share of the residual's holdout mean square one more term must remove
MIN_R2 = 0.05         # a joint's law must explain this share of its holdout torque residual


@dataclass
class TorqueSamples:
    """Torque residual samples of one joint set: ``r`` (N, J) N·m, ``features`` (N, J, N_TERMS),
    ``ok`` (N, J) bool (fast enough and finite), ``holdout`` (N,) bool (a holdout sample)."""

    r: np.ndarray
    features: np.ndarray
    ok: np.ndarray
    holdout: np.ndarray


def _smooth(x: np.ndarray, dt: float, deriv: int = 0) -> np.ndarray:
    w = max(5, int(round(SMOOTH_S / dt)) | 1)
    w = min(w, (len(x) // 2) * 2 - 1)
    return savgol_filter(x, w, 2, deriv=deriv, delta=dt, axis=0, mode="interp")


def torque_residual(mj_model, base, trials, ranges: list[tuple[int, int, int, bool]], qadr, dadr,
                    q_ref: np.ndarray) -> TorqueSamples:
    """Inverse-dynamics torque residual of the model ``base`` (``ModelParams``) on the recorded
    samples of ``ranges`` [(trial, begin, end, is_holdout)] (fixed base only). ``q_ref`` (J,) rad
    is the pose the position term is measured from."""
    m = mj_model.__copy__()
    m.dof_damping[dadr] = base.damping
    m.dof_armature[dadr] = base.armature
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    # the Euler integrator takes joint damping implicitly: invert the discrete-time step
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    d = mujoco.MjData(m)
    out_r, out_f, out_ok, out_h = [], [], [], []
    for ti, b, e, hold in ranges:
        tr = trials[ti]
        rows = b + np.flatnonzero(tr.has[b:e])
        if len(rows) < 20:
            continue
        dt = float(np.median(np.diff(rows))) * 0.002
        q = _smooth(tr.q[rows], dt) - base.encoder_offset
        qd = _smooth(tr.qd[rows], dt)
        # the Euler step from sample i to i + 1: a forward difference of the smoothed velocity
        qdd = np.empty_like(qd)
        qdd[:-1] = np.diff(qd, axis=0) / dt
        qdd[-1] = qdd[-2]
        tau = _smooth(tr.tau[rows], dt)
        need = np.empty_like(q)
        for i in range(len(rows)):
            d.qpos[qadr], d.qvel[dadr], d.qacc[dadr] = q[i], qd[i], qdd[i]
            mujoco.mj_inverse(m, d)
            need[i] = d.qfrc_inverse[dadr]
        r = need - tau + base.frictionloss * np.sign(qd)
        out_r.append(r)
        out_f.append(correction_features(q - q_ref, qd, tau))
        out_ok.append((np.abs(qd) > MIN_SPEED) & np.isfinite(r))
        out_h.append(np.full(len(rows), hold))
    cat = lambda xs: np.concatenate(xs, axis=0)
    return TorqueSamples(cat(out_r), cat(out_f), cat(out_ok), cat(out_h))


@dataclass
class SparseLaw:
    """One joint's discovered law: ``coef`` (N_TERMS,) in ``TERMS`` order (zeros for terms left
    out), ``share`` (N_TERMS,) of the holdout mean square each selected term removed when it was
    added, ``r2`` the holdout share of the residual's mean square the law removes, ``n`` samples."""

    coef: np.ndarray
    share: np.ndarray
    r2: float
    n: int

    @property
    def n_terms(self) -> int:
        return int(np.count_nonzero(self.coef))


def omp_path(X: np.ndarray, y: np.ndarray, max_terms: int) -> list[tuple[list[int], np.ndarray]]:
    """Orthogonal matching pursuit: [(selected columns, least-squares coefficients)] for 1 ..
    ``max_terms`` terms; at each step the column most correlated with the current residual joins."""
    scale = np.linalg.norm(X, axis=0)
    scale[scale == 0] = 1.0
    Xn = X / scale
    sel: list[int] = []
    res = y.copy()
    path = []
    for _ in range(min(max_terms, X.shape[1])):
        corr = np.abs(Xn.T @ res)
        corr[sel] = -1.0
        sel.append(int(np.argmax(corr)))
        c, *_ = np.linalg.lstsq(X[:, sel], y, rcond=None)
        res = y - X[:, sel] @ c
        path.append((list(sel), c))
    return path


def fit_sparse_law(samples: TorqueSamples, j: int, max_terms: int = MAX_TERMS) -> SparseLaw | None:
    """The sparse law of joint ``j`` with holdout-chosen sparsity, or None when no term explains
    ``MIN_R2`` of the holdout residual (or there are too few samples)."""
    ok = samples.ok[:, j]
    fit, hold = ok & ~samples.holdout, ok & samples.holdout
    if fit.sum() < 50 or hold.sum() < 50:
        return None
    X, y = samples.features[:, j, :], samples.r[:, j]
    ms0 = float(np.mean(y[hold] ** 2))
    path = omp_path(X[fit], y[fit], max_terms)
    mse = [ms0] + [float(np.mean((y[hold] - X[hold][:, s] @ c) ** 2)) for s, c in path]
    k = 0
    for i in range(1, len(mse)):
        if mse[k] - mse[i] > MIN_TERM_GAIN * ms0 * (i - k):
            k = i
    r2 = 1.0 - mse[k] / max(ms0, 1e-12)
    if k == 0 or r2 < MIN_R2:
        return None
    sel, c = path[k - 1]
    coef, share = np.zeros(N_TERMS), np.zeros(N_TERMS)
    coef[sel] = c
    for i, col in enumerate(sel):
        share[col] = (mse[i] - mse[i + 1]) / ms0
    return SparseLaw(coef, share, float(r2), int(hold.sum()))


def best_single_term(samples: TorqueSamples, j: int) -> tuple[str, float] | None:
    """The term (its formula) whose values correlate most with joint ``j``'s holdout torque
    residual, and that correlation; None without enough samples."""
    hold = samples.ok[:, j] & samples.holdout
    if hold.sum() < 50:
        return None
    y = samples.r[hold, j]
    best = ("", 0.0)
    for k, t in enumerate(TERMS[:-1]):  # the constant has no correlation
        x = samples.features[hold, j, k]
        if np.std(x) > 0 and np.std(y) > 0:
            c = float(np.corrcoef(x, y)[0, 1])
            if abs(c) > abs(best[1]):
                best = (t.formula, c)
    return best if best[0] else None
