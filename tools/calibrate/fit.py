"""Fitting: CMA-ES over a candidate's parameters, one batched replay per generation, then a
local parabolic refine along each coordinate (batched too).

The search runs in the unit cube of the effect's bounds (``effects.Bound``); the objective of a
whole population is one call ``f(X) -> (popsize,)``, which the caller evaluates as one replay of
popsize x segments worlds.
"""

from __future__ import annotations

from collections.abc import Callable

import cma
import numpy as np


def cma_fit(f: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, sigma0: float = 0.15, popsize: int = 8,
            maxiter: int = 10, seed: int = 0, integer_mask: np.ndarray | None = None,
            scales: np.ndarray | None = None):
    """Minimize ``f`` over [0, 1]^n from ``x0``. Returns (x_best, f_best, evaluated X, evaluated f).

    ``scales`` (n,) spread of each coordinate in units of the unit cube (integer steps need a
    coarser spread)."""
    x0 = np.clip(np.asarray(x0, float), 0.0, 1.0)
    n = len(x0)
    # pycma is unreliable in one dimension (its per-coordinate std bookkeeping can fail): search
    # in two, the second coordinate a dummy the objective never sees.
    pad = max(0, 2 - n)
    opts = {"bounds": [0.0, 1.0], "popsize": popsize, "maxiter": maxiter, "seed": int(seed) + 1,
            "verbose": -9, "tolfun": 1e-6, "tolx": 1e-4}
    if scales is not None:
        opts["CMA_stds"] = list(np.asarray(scales, float)) + [1.0] * pad
    es = cma.CMAEvolutionStrategy(list(x0) + [0.5] * pad, sigma0, opts)
    X_all, f_all = [x0[None]], [f(x0[None])]
    best_x, best_f = x0, float(f_all[0][0])
    while not es.stop():
        Xp = np.array(es.ask())
        X = Xp[:, :n]
        fx = np.asarray(f(X), float)
        try:
            es.tell(list(Xp), list(fx))
        except ValueError:  # pycma internal failure: keep what was found
            break
        finally:
            X_all.append(X)
            f_all.append(fx)
            i = int(np.argmin(fx))
            if fx[i] < best_f:
                best_x, best_f = X[i].copy(), float(fx[i])
    return best_x, best_f, np.concatenate(X_all), np.concatenate(f_all)


def parabolic_refine(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, fx: float, h: float = 0.03):
    """One batched local step: evaluate x +- h e_i for every coordinate and move each coordinate to
    the vertex of its parabola (clipped to +-2h); keeps the result only if it improves."""
    n = len(x)
    if n == 0:
        return x, fx, np.full(n, np.nan)
    P = [x]
    for i in range(n):
        for s in (-h, h):
            p = x.copy()
            p[i] = np.clip(p[i] + s, 0, 1)
            P.append(p)
    P = np.array(P)
    fp = np.asarray(f(P), float)
    f0 = fp[0]
    step = np.zeros(n)
    curv = np.full(n, np.nan)
    for i in range(n):
        fm, fpl = fp[1 + 2 * i], fp[2 + 2 * i]
        c = (fpl + fm - 2 * f0) / h**2
        curv[i] = c
        if c > 0:
            step[i] = np.clip(-(fpl - fm) / (2 * h) / c, -2 * h, 2 * h)
    cand = np.clip(x + step, 0, 1)
    fc = float(np.asarray(f(cand[None]), float)[0])
    best = min((fx, 0), (f0, 1), (fc, 2))
    xs = [x, x, cand]
    return xs[best[1]], best[0], curv


def separable_cma(f_groups: Callable[[list[np.ndarray]], np.ndarray], x0s: list[np.ndarray], sigma0: float = 0.15,
                  popsize: int = 8, maxiter: int = 10, seed: int = 0):
    """Independent CMA-ES runs for G parameter groups (one per joint) that share every replay.

    ``f_groups([X_0, ..., X_{G-1}]) -> (popsize, G)``: candidate i of every group is simulated in
    the same world i, and column g scores group g on its own (its joint's gap). On a robot whose
    joints barely couple (a stand) this fits G joints for the price of one.
    Returns per group (x_best, f_best, evaluated X, evaluated f).
    """
    G = len(x0s)
    ess, pads = [], []
    for g, x0 in enumerate(x0s):
        x0 = np.clip(np.asarray(x0, float), 0, 1)
        pad = max(0, 2 - len(x0))
        pads.append(pad)
        ess.append(cma.CMAEvolutionStrategy(list(x0) + [0.5] * pad, sigma0,
                                            {"bounds": [0.0, 1.0], "popsize": popsize, "maxiter": maxiter,
                                             "seed": int(seed) + 1 + g, "verbose": -9, "tolfun": 1e-6, "tolx": 1e-4}))
    f0 = np.asarray(f_groups([np.asarray(x, float)[None] for x in x0s]), float)[0]
    best = [(np.clip(np.asarray(x, float), 0, 1), float(f0[g])) for g, x in enumerate(x0s)]
    hist = [([best[g][0][None]], [np.array([f0[g]])]) for g in range(G)]
    active = [True] * G
    for _ in range(maxiter):
        if not any(active):
            break
        asks = []
        for g, es in enumerate(ess):
            if active[g] and not es.stop():
                asks.append(np.array(es.ask()))
            else:
                active[g] = False
                asks.append(np.repeat(np.concatenate([best[g][0], [0.5] * pads[g]])[None], popsize, 0))
        X = [a[:, : len(x0s[g])] for g, a in enumerate(asks)]
        F = np.asarray(f_groups(X), float)
        for g, es in enumerate(ess):
            if not active[g]:
                continue
            try:
                es.tell(list(asks[g]), list(F[:, g]))
            except ValueError:
                active[g] = False
            hist[g][0].append(X[g])
            hist[g][1].append(F[:, g])
            i = int(np.argmin(F[:, g]))
            if F[i, g] < best[g][1]:
                best[g] = (X[g][i].copy(), float(F[i, g]))
    return [(best[g][0], best[g][1], np.concatenate(hist[g][0]), np.concatenate(hist[g][1])) for g in range(G)]
