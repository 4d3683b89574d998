"""Localization: break the nominal gap down by joint, signal and regime.

Regimes are masks on the recorded samples: speed bands of the measured joint speed, velocity
reversals (+-30 ms around a sign change of the smoothed joint velocity), torque sign, and for a
floating base stance / swing of each leg (stance: the leg's knee effort above its median). The
score of (signal, joint, regime) is the aligned gap restricted to those samples, in noise units.
"""

from __future__ import annotations

import numpy as np

from .metrics import CONTRACT_NAME, SIGNALS


def _smooth(x: np.ndarray, w: int = 9) -> np.ndarray:
    k = np.ones(w) / w
    x = np.nan_to_num(x)
    return np.apply_along_axis(lambda v: np.convolve(v, k, mode="same"), 1, x)


def regimes(real, floating: bool, joint_names: list[str]) -> dict[str, np.ndarray]:
    """name -> (S, L, J) bool masks on the real samples."""
    qd = real.data["qd"]
    tau = real.data["tau"]
    speed = np.abs(np.nan_to_num(qd))
    out = {
        "all": np.isfinite(qd),
        "low speed": speed < 0.3,
        "mid speed": (speed >= 0.3) & (speed < 2.0),
        "high speed": speed >= 2.0,
        "positive torque": np.nan_to_num(tau) > 0.3,
        "negative torque": np.nan_to_num(tau) < -0.3,
    }
    S, L, J = qd.shape
    rev = np.zeros((S, L, J), bool)
    for j in range(J):
        v = _smooth(qd[..., j])
        ch = (np.sign(v[:, 1:]) != np.sign(v[:, :-1])) & (np.abs(v[:, 1:] - v[:, :-1]) < 1.0)
        idx = np.argwhere(ch)
        for s, k in idx:
            rev[s, max(k - 15, 0) : k + 15, j] = True
    out["velocity reversals"] = rev
    if floating:
        st = np.zeros((S, L, J), bool)
        legs = sorted({n.split("_")[0] for n in joint_names})
        for leg in legs:
            cols = [i for i, n in enumerate(joint_names) if n.startswith(leg + "_")]
            knee = [i for i in cols if "calf" in joint_names[i]] or cols[-1:]
            a = np.abs(np.nan_to_num(tau[..., knee[0]]))
            m = a > np.median(a)
            for c in cols:
                st[..., c] = m
        out["stance"] = st
        out["swing"] = ~st
    return out


def localize(ssr_samples: dict[str, np.ndarray], real, masks: dict[str, np.ndarray], joint_names: list[str],
             top: int = 40) -> list[dict]:
    """Ranked mismatch list. ``ssr_samples[key]``: (S, L, C) squared residual / sigma^2 per sample."""
    rows = []
    for key in SIGNALS:
        r2 = ssr_samples[key]
        valid = real.mask[key]
        for name, m in masks.items():
            mm = m & valid
            n = mm.sum(axis=(0, 1))
            e = np.where(n > 50, (np.where(mm, r2, 0).sum(axis=(0, 1)) / np.maximum(n, 1)) - 1.0, 0.0)
            for j, jn in enumerate(joint_names):
                rows.append({"signal": CONTRACT_NAME[key], "joint": jn, "regime": name,
                             "score": float(np.sqrt(max(e[j], 0.0))), "samples": int(n[j])})
    for key in ("base_pos", "gyro"):
        if key in ssr_samples:
            r2 = ssr_samples[key]
            valid = real.mask[key]
            e = (np.where(valid, r2, 0).sum() / max(valid.sum(), 1)) - 1.0
            rows.append({"signal": CONTRACT_NAME[key], "joint": None, "regime": "all",
                         "score": float(np.sqrt(max(e, 0.0))), "samples": int(valid.sum())})
    rows.sort(key=lambda r: -r["score"])
    return [r for r in rows if r["score"] > 0][:top]
