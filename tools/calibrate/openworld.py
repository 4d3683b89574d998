"""Open world: what remains after the accepted effects (``unexplained``), and discovering a
physical law for it (``Discovery``).

* ``unexplained``: every channel (signal x joint) of the calibrated model's holdout gap whose excess
  is significant (the 0.1 % bootstrap lower bound over holdout segments above zero, and at least
  ``MIN_CHANNEL_EXCESS`` noise variances) and that holds at least ``MIN_ROW_SHARE`` of the remaining
  squared gap. Each row gives the regime where the residual concentrates most (the regimes of
  ``localize`` plus high load, either side of the joint's range and late in the log), its share
  of the nominal squared holdout gap, and a one-sentence signature: on a fixed base, the term of
  the torque-correction basis its inverse-dynamics torque residual correlates with most.
* ``Discovery``: on the worst remaining joints, a sparse torque law (``discover``) applied as a
  discovered torque correction, kept only if it passes the library's holdout test and no library
  effect fitted in the last round removes as much of the holdout gap.
"""

from __future__ import annotations

import numpy as np

from legged_lab.effects import REFERENCE_KEY, TERM_KEYS, TERMS, apply_correction, correction_text
from legged_lab.effects.correction import physics_name

from .discover import MAX_TERMS, best_single_term, fit_sparse_law, torque_residual
from .localize import regimes
from .metrics import CONTRACT_NAME, SIGNAL_WEIGHT, excess, gap2, joint_gap2

MIN_CHANNEL_EXCESS = 0.1  # noise variances: smallest excess of an unexplained channel
MIN_ROW_SHARE = 0.1       # share of the remaining squared gap an unexplained channel must hold
MAX_ROWS = 6
MAX_JOINTS = 3            # joints a discovered correction is fitted on at once


def extra_regimes(real, trials) -> dict[str, np.ndarray]:
    """(S, L, J) masks: high load (|effort| in the joint's top quarter), the upper and lower
    half of the joint's recorded range, and late in the log (segments starting in the last third
    of their recording)."""
    tau, q = np.abs(np.nan_to_num(real.data["tau"])), real.data["q"]
    load = np.nanpercentile(np.where(real.mask["tau"], tau, np.nan), 75, axis=(0, 1))
    mid = np.nanmedian(q, axis=(0, 1))
    late = np.array([s.start >= 2 * trials[s.trial].n / 3 for s in real.segments])
    return {"high load": tau >= load, "upper half of the range": np.nan_to_num(q) > mid,
            "lower half of the range": np.nan_to_num(q) <= mid,
            "late in the log": np.broadcast_to(late[:, None, None], q.shape).copy()}


def channel_lower_bounds(ssr_m: dict, real, n: int = 400, seed: int = 0, q: float = 0.001) -> dict:
    """Per signal (C,): the ``q`` bootstrap quantile over segment resamples of each channel's excess."""
    rng = np.random.default_rng(seed)
    S = len(real.segments)
    sels = rng.integers(0, S, (n, S))
    out = {}
    for key, v in ssr_m.items():
        cnt = real.count[key]
        boots = v[sels].sum(axis=1) / np.maximum(cnt[sels].sum(axis=1), 1) - 1.0  # (n, C)
        out[key] = np.quantile(boots, q, axis=0)
    return out


def _best_regime(r2: np.ndarray, valid: np.ndarray, masks: dict, col: int | None) -> tuple[str, float]:
    """Regime (other than all) where the excess of channel ``col`` is largest relative to its
    whole excess, and that ratio; ``r2`` (S, L, C) squared residual / sigma^2. A signal of no
    joint (``col`` None) has no regimes here."""
    if col is None:
        return "all", 1.0
    x, v = r2[..., col], valid[..., col]
    e_all = max(float(x[v].mean()) - 1.0, 1e-9)
    best = ("all", 1.0)
    for name, m in masks.items():
        mm = m[..., col] & v
        if name == "all" or mm.sum() < max(50, 0.05 * v.sum()):
            continue
        ratio = (float(x[mm].mean()) - 1.0) / e_all
        if ratio > best[1]:
            best = (name, ratio)
    return best


def unexplained(cal, ssr_hold: dict, traces, e_nom_hold: dict, model, torque=None) -> list[dict]:
    """The ``unexplained`` rows of ``model`` (the calibrated model) from its holdout ssr and traces;
    ``torque`` (``TorqueSamples`` of that model, fixed base) gives the signatures."""
    real = cal.real_hold
    e = excess(ssr_hold, real)
    g2_left, g2_nom = gap2(e), max(gap2(e_nom_hold), 1e-9)
    if g2_left <= 0.01:
        return []
    lo = channel_lower_bounds(ssr_hold, real, seed=cal.opts.seed)
    wsum = sum(SIGNAL_WEIGHT[k] for k in e)
    r2 = cal._residual2(traces, real)
    masks = {**regimes(real, cal.floating, cal.robot.joint_names), **extra_regimes(real, cal.trials)}
    rows = []
    for key, v in e.items():
        for c in range(len(v)):
            contrib = SIGNAL_WEIGHT[key] * v[c] / (len(v) * wsum)
            if lo[key][c] <= 0 or v[c] < MIN_CHANNEL_EXCESS or contrib < MIN_ROW_SHARE * g2_left:
                continue
            per_joint = key in ("q", "qd", "tau")
            joint = cal.robot.joint_names[c] if per_joint else None
            regime, ratio = _best_regime(r2[key], real.mask[key], masks, c if per_joint else None)
            rows.append({"signal": CONTRACT_NAME[key], "joint": joint, "regime": regime,
                         "share_of_gap": round(float(contrib / g2_nom), 4),
                         "signature": _signature(key, joint, c, regime, ratio, v[c], torque, model)})
    rows.sort(key=lambda r: -r["share_of_gap"])
    return rows[:MAX_ROWS]


def _signature(key, joint, c, regime, ratio, e_c, torque, model) -> str:
    where = (f"largest in {regime} ({ratio:.1f}x its mean excess)" if regime != "all"
             else "spread evenly over the regimes")
    what = f"the {CONTRACT_NAME[key].replace('_', ' ')} residual{' of ' + joint if joint else ''}"
    if joint is not None and torque is not None:
        r = torque.r - _correction_of(torque, model)
        best = best_single_term(type(torque)(r, torque.features, torque.ok, torque.holdout), c)
        if best is not None and abs(best[1]) >= 0.3:
            return (f"The joint torque the model misses on {joint} follows {best[0]} (correlation "
                    f"{best[1]:+.2f} on held-out samples); {what} is {where}.")
    return f"{what[0].upper()}{what[1:]} ({np.sqrt(max(e_c, 0)):.2g}x the sensor noise) is {where}."


def _correction_of(torque, model) -> np.ndarray:
    """(N, J) torque of ``model``'s discovered correction at the samples (0 without one)."""
    if model.correction is None:
        return np.zeros_like(torque.r)
    return (torque.features * model.correction[None]).sum(-1)


STIFFNESS, BIAS = TERM_KEYS.index("stiffness_Nm_per_rad"), TERM_KEYS.index("bias_Nm")


def spring_form(coef: np.ndarray, q_ref: float) -> dict[str, float]:
    """Contract params of one joint's law; a position term and a constant together are one spring
    about its rest angle: ``k (q - q_ref) + b = k (q - (q_ref - b / k))`` (the same torque)."""
    p = {TERM_KEYS[k]: float(coef[k]) for k in np.flatnonzero(coef)}
    if "stiffness_Nm_per_rad" in p:
        k, b = p["stiffness_Nm_per_rad"], p.get("bias_Nm", 0.0)
        fold = abs(b) < abs(k) * np.pi  # a rest angle within half a turn of the default pose
        p[REFERENCE_KEY] = q_ref - b / k if fold else q_ref
        if fold:
            p.pop("bias_Nm", None)
    return p


class Discovery:
    """Fits and tests a discovered torque correction on top of the calibrated model ``base``."""

    def __init__(self, cal):
        self.cal = cal
        robot = cal.robot
        try:
            self.q_ref = np.array(robot.per_joint(robot.default_joint_pos, "default_joint_pos"), float)
        except (KeyError, ValueError, TypeError):
            self.q_ref = np.zeros(cal.J)

    def samples(self, model):
        cal = self.cal
        ranges = [(t, b, e, False) for t, b, e in cal.fit_ranges] + [(t, b, e, True) for t, b, e in cal.hold_ranges]
        rp = cal.replayer
        return torque_residual(rp.mj_model, model, cal.trials, ranges, rp.qadr, rp.dadr, self.q_ref)

    def worst_joints(self, ssr_hold) -> list[int]:
        jg = joint_gap2(excess(ssr_hold, self.cal.real_hold))
        order = [int(j) for j in np.argsort(-jg) if jg[j] > 0.05 and jg[j] >= 0.3 * jg.max()]
        return order[:MAX_JOINTS]

    def propose(self, base, ssr_hold):
        """(joints, laws, model with the correction, samples) or None with a reason."""
        joints = self.worst_joints(ssr_hold)
        if not joints:
            return None, "no joint holds a clear share of the remaining holdout gap"
        samples = self.samples(base)
        laws = {j: fit_sparse_law(samples, j) for j in joints}
        laws = {j: law for j, law in laws.items() if law is not None}
        if not laws:
            names = [self.cal.robot.joint_names[j] for j in joints]
            return None, (f"no law of at most {MAX_TERMS} terms explains 5% of the held-out torque residual "
                          f"of {', '.join(names)}")
        laws = self._prune(base, laws)
        return (laws, self.model(base, laws), samples), ""

    def model(self, base, laws: dict):
        js = sorted(laws)
        return apply_correction(base, js, np.stack([laws[j].coef for j in js]), self.q_ref[js])

    def _prune(self, base, laws: dict) -> dict:
        """Drop joints whose law adds less than 5% of the correction's fit improvement."""
        if len(laws) < 2:
            return laws
        cal = self.cal
        js = sorted(laws)
        models = [base, self.model(base, laws)] + [self.model(base, {k: laws[k] for k in js if k != j}) for j in js]
        g = cal.gap2_of(models, cal.real_cma)
        gain = g[0] - g[1]
        keep = {j: laws[j] for i, j in enumerate(js) if gain > 0 and g[2 + i] - g[1] >= 0.05 * gain}
        return keep or laws

    def contract(self, laws: dict, improvement: float, d: float, sd: float) -> list[dict]:
        """The discovered effects in the contract's form, one per physics name."""
        groups: dict[str, list[int]] = {}
        for j, law in laws.items():
            name = "joint_spring" if law.coef[STIFFNESS] != 0 else physics_name(law.coef, law.share)
            groups.setdefault(name, []).append(j)
        out = []
        for name, js in groups.items():
            params = {self.cal.robot.joint_names[j]: spring_form(laws[j].coef, float(self.q_ref[j])) for j in sorted(js)}
            out.append({"type": name, "joints": list(params), "params": params, "discovered": True,
                        "holdout_improvement": round(max(0.0, min(1.0, improvement)), 4),
                        "evidence": self._evidence(laws, js, params, improvement, d, sd)})
        return out

    def _evidence(self, laws, js, params, improvement, d, sd) -> str:
        names = self.cal.robot.joint_names
        law_txt = "; ".join(f"{names[j]}: {correction_text(params[names[j]])}" for j in sorted(js))
        fits = ", ".join(f"R² {laws[j].r2:.2f} on {laws[j].n} held-out samples of {names[j]}" for j in sorted(js))
        return (f"A joint torque besides the motor's, outside the effect table: {law_txt} (N·m; q rad, qd rad/s, "
                f"tau_motor N·m). Chosen by orthogonal matching pursuit over {len(TERMS)} terms, the number of "
                f"terms on held-out samples, from the inverse-dynamics torque residual of the calibrated model "
                f"({fits}); replayed, it removes {improvement:.0%} of the nominal holdout gap, "
                f"{d / max(sd, 1e-9):.0f} bootstrap sd above zero.")
