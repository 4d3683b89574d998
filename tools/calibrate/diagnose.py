"""The hypothesis loop: nominal gap -> localization -> screening -> fitting -> holdout test.

Each round (greedy forward selection, at most ``max_effects`` rounds):

1. Screening: every effect type of the library is tried at a few grid values, applied to every
   joint at once on top of the current model, in one batched replay. On a robot whose joints are
   weakly coupled (a stand, mostly) each joint's own gap tells whether that effect explains that
   joint's mismatch, so one replay screens all joints. A per-joint type proposes the joints where
   it removes a clear share of the joint's gap; a global type is scored on the whole gap.
2. Fitting: the best-scoring candidates are fitted with CMA-ES (one replay per generation of
   popsize x segments worlds) and a batched parabolic refine; latency (whole physics steps) by an
   exhaustive search over the steps.
3. Holdout test: each fitted candidate and the current model replay the holdout segments. A
   candidate is accepted only if it lowers the squared holdout gap by more than the noise floor
   (the 99.5% one-sided bootstrap lower bound of the paired improvement over holdout segments
   must be > 0, and the improvement must exceed the improved model's own floor and at least
   ``MIN_EXCESS`` noise variances), explains at least ``MIN_SHARE`` of the current gap, and has
   the best penalized score (improvement minus ``PARAM_PENALTY`` per parameter, an AIC-like
   charge). Otherwise the loop stops; what was tried goes to ``rejected`` with its scores.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from legged_lab.io import RecordingError, read_recording

from . import effects as fx
from .effects import EFFECTS, ModelParams
from .fit import cma_fit, parabolic_refine, separable_cma
from .localize import localize, regimes
from .metrics import (
    CONTRACT_NAME,
    FLOATING_SIGNALS,
    SIGNALS,
    WINDOW_STEPS,
    Real,
    bootstrap_gaps,
    distributional,
    excess,
    gap,
    gap2,
    joint_gap2,
    noise_sigma,
    ssr,
)
from .openworld import Discovery, unexplained
from .replay import BURN_IN, MAX_DELAY, Replayer, make_segments, prepare_trial
from .robot import load_robot

FORMAT_VERSION = "1.1"  # diagnosis.json: the contract's version 1 plus ``unexplained``
MIN_EXCESS = 0.01     # noise variances: smallest squared-gap change that counts
MIN_SHARE = 0.10      # an effect must remove this share of the current squared holdout gap
PARAM_PENALTY = 0.01  # per fitted parameter, in shares of the nominal squared gap


class InputError(ValueError):
    """Bad input: the CLI prints it in one line and exits non-zero."""


@dataclass
class Options:
    seed: int = 0
    device: str = "cpu"
    seg_len: int = 300            # physics steps per replayed segment (0.6 s at 500 Hz)
    n_fit_segments: int = 24
    n_screen_segments: int = 12
    n_cma_segments: int = 10
    n_holdout_segments: int = 48
    cma_popsize: int = 8
    cma_maxiter: int = 10
    top_candidates: int = 2
    max_effects: int = 3
    chunk: int = 64
    types: tuple[str, ...] | None = None  # restrict the library (tests)
    floating_scale: float = 0.5   # floating base steps ~5x slower: fewer segments per stage


# Screening grids, absolute values (per-joint types: applied to every joint at once).
GRID: dict[str, list] = {
    "coulomb_friction": [0.35, 0.6, 1.0, 1.6, 2.4],
    "viscous_damping": [0.3, 0.7, 1.4, 3.0, 5.0],
    "armature": [0.004, 0.02, 0.035, 0.06],
    "backlash": [0.01, 0.025, 0.05],
    "encoder_offset": [-0.06, -0.03, 0.03, 0.06],
    "motor_strength": [0.7, 0.85, 1.15],
    "torque_speed_limit": [(s, n) for s in (1.0, 0.67) for n in (10.0, 16.0, 25.0)],  # stall as x limit
    "actuator_latency": [0.002, 0.004, 0.006, 0.01, 0.016],
    "pd_gain_scale": [(kp, kd) for kp in (0.8, 1.0, 1.2) for kd in (0.7, 1.0, 1.4) if (kp, kd) != (1.0, 1.0)],
    "payload": [(m, x) for m in (1.0, 2.0) for x in (-0.05, 0.05)],
    "foot_friction": [0.3, 0.5, 1.2],
}


FLOATING_GRID: dict[str, list] = {
    "coulomb_friction": [1.0], "viscous_damping": [4.0], "armature": [0.03], "backlash": [0.03],
    "encoder_offset": [-0.04, 0.04], "motor_strength": [0.8], "torque_speed_limit": [(0.67, 16.0)],
}


def _reorder(rec, joint_names: list[str]):
    missing = [n for n in joint_names if n not in rec.joint_names]
    if missing:
        raise InputError(f"{rec.path}: the recording lacks joints {missing} of robot {rec.robot!r}")
    idx = [rec.joint_names.index(n) for n in joint_names]
    for part in (rec.joint_states, rec.joint_commands):
        for k, v in vars(part).items():
            if k != "time" and isinstance(v, np.ndarray) and v.ndim == 2:
                setattr(part, k, v[:, idx])
    rec.joint_names = list(joint_names)
    return rec


def load_recordings(fit_paths, holdout_paths, robot_name=None):
    """(robot, fit recordings, holdout recordings, excluded samples: see ``inputs.check_recordings``)."""
    from .inputs import check_recordings

    robot_asked = robot_name is not None
    if not fit_paths:
        raise InputError("no recordings given")
    recs = []
    for p in list(fit_paths) + list(holdout_paths or []):
        try:
            recs.append(read_recording(p))
        except RecordingError as e:
            raise InputError(str(e)) from None
    robots = {r.robot for r in recs}
    if len(robots) > 1:
        raise InputError(f"recordings of different robots: {sorted(robots)}")
    if robot_name is None:
        robot_name = robots.pop()
    try:
        robot = load_robot(robot_name)
    except ValueError as e:
        raise InputError(str(e)) from None
    setups = {r.setup for r in recs}
    if len(setups) > 1:
        raise InputError(f"recordings of different setups {sorted(setups)}; calibrate each setup on its own")
    excluded = check_recordings(recs, len(fit_paths), robot, robot_asked)
    for r in recs:
        if r.control != "joint_pd":
            raise InputError(f"{r.path}: control {r.control!r} is not supported (only joint_pd)")
        if len(r.joint_states.time) < 200:
            raise InputError(f"{r.path}: only {len(r.joint_states.time)} joint states; need at least 200")
        _reorder(r, robot.joint_names)
    if setups == {"fixed_base"}:
        poses = {(tuple(np.round(r.base_pos, 6)), tuple(np.round(r.base_quat, 6))) for r in recs}
        if len(poses) > 1:
            raise InputError("fixed_base recordings on different stands (base_pos/base_quat differ)")
    nf = len(fit_paths)
    return robot, recs[:nf], recs[nf:], excluded


@dataclass
class Candidate:
    type: str
    joints: list[int]
    x0: np.ndarray               # physical initial values (flat)
    predicted: float             # screening improvement of the squared fit gap
    all_joints: bool = False
    shared: bool = False         # one value for every joint of the group (one fitted parameter)
    values: np.ndarray | None = None
    fit_gap2: float = float("nan")
    spread: np.ndarray | None = None
    evals: int = 0


@dataclass
class Result:
    diagnosis: dict
    extra: dict = field(default_factory=dict)


class Calibrator:
    def __init__(self, fit_paths, holdout_paths=None, robot_name=None, opts: Options | None = None, log=print):
        self.opts = opts or Options()
        self.log = log
        self.t_start = time.perf_counter()
        robot, fit_recs, hold_recs, self.excluded_samples = load_recordings(fit_paths, holdout_paths, robot_name)
        self.robot = robot
        self.J = len(robot.joint_names)
        self.setup = fit_recs[0].setup
        self.floating = self.setup == "floating_base"
        try:
            trials = [prepare_trial(r) for r in fit_recs + hold_recs]
        except ValueError as e:
            raise InputError(str(e)) from None
        self.trials = trials
        L = self.opts.seg_len
        nf = len(fit_recs)
        if hold_recs:
            fit_ranges = [(i, 0, trials[i].n) for i in range(nf)]
            hold_ranges = [(i, 0, trials[i].n) for i in range(nf, len(trials))]
            self.split = {"fit": [str(p) for p in fit_paths], "holdout": [str(p) for p in holdout_paths]}
        else:
            fit_ranges, hold_ranges = [], []
            for i in range(nf):
                cut = int(0.75 * trials[i].n)
                fit_ranges.append((i, 0, cut))
                hold_ranges.append((i, cut, trials[i].n))
            self.split = {"fit": [f"{p} [first 75%]" for p in fit_paths],
                          "holdout": [f"{p} [last 25%]" for p in fit_paths]}
        o = self.opts
        if self.floating and o.floating_scale != 1.0:
            import dataclasses

            k = o.floating_scale
            o = self.opts = dataclasses.replace(
                o, n_fit_segments=max(4, int(o.n_fit_segments * k)), n_screen_segments=max(3, int(o.n_screen_segments * k)),
                n_cma_segments=max(3, int(o.n_cma_segments * k)), n_holdout_segments=max(8, int(o.n_holdout_segments * k)),
                cma_maxiter=max(4, int(o.cma_maxiter * 0.8)), floating_scale=1.0)
        self.fit_ranges, self.hold_ranges = fit_ranges, hold_ranges
        self.fit_segs = make_segments(trials, fit_ranges, L, o.n_fit_segments)
        self.hold_segs = make_segments(trials, hold_ranges, L, o.n_holdout_segments)
        if len(self.fit_segs) < 2 or len(self.hold_segs) < 2:
            raise InputError(f"recordings too short: need at least {4 * L * 0.002 / 0.75:.1f} s of data "
                             f"({len(self.fit_segs)} fit and {len(self.hold_segs)} holdout segments of {L * 0.002:.1f} s)")
        self.screen_segs = self._subset(self.fit_segs, o.n_screen_segments)
        self.cma_segs = self._subset(self.fit_segs, o.n_cma_segments)
        self.signals = SIGNALS + (FLOATING_SIGNALS if self.floating else ())
        self.sigma = self._noise(trials[:nf] if hold_recs else trials)
        mk = lambda segs: Real(trials, segs, self.signals, self.sigma, BURN_IN)
        self.real_fit, self.real_hold = mk(self.fit_segs), mk(self.hold_segs)
        self.real_screen, self.real_cma = mk(self.screen_segs), mk(self.cma_segs)
        r0 = fit_recs[0]
        chunk = o.chunk
        if str(o.device).startswith("cuda") and chunk == Options.chunk:
            chunk = 512  # a GPU wants many worlds per launch; a screening round then is one chunk
        self.replayer = Replayer(robot, self.setup, trials, r0.base_pos, r0.base_quat, o.device, chunk, L)
        self.nominal = fx.nominal_params(self.replayer.mj_model, robot, self.replayer.dadr)
        self.types = [t for t in (o.types or EFFECTS) if self.floating or not EFFECTS[t].floating_only]
        self.limit = np.array(robot.per_joint(robot.torque_limit, "torque_limit"))

    @staticmethod
    def _subset(segs, n):
        if len(segs) <= n:
            return list(segs)
        return [segs[i] for i in np.round(np.linspace(0, len(segs) - 1, n)).astype(int)]

    def _noise(self, trials) -> dict[str, np.ndarray]:
        out = {}
        for key in self.signals:
            src = "base_meas" if key == "base_pos" else key
            out[key] = np.median(np.stack([noise_sigma(getattr(t, src), key) for t in trials]), axis=0)
        return out

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, models: list[ModelParams], real: Real, traces: bool = False):
        segs = real.segments
        items = [(m, s) for m in models for s in segs]
        out = self.replayer.run(items)
        S = len(segs)
        seg_index = np.tile(np.arange(S), len(models))
        flat = ssr(out, real, seg_index)
        per_model = [{k: v[i * S : (i + 1) * S] for k, v in flat.items()} for i in range(len(models))]
        return (per_model, out) if traces else per_model

    def gap2_of(self, models, real) -> np.ndarray:
        return np.array([gap2(excess(s, real)) for s in self.evaluate(models, real)])

    # -- screening ----------------------------------------------------------------------------
    def _grid_models(self, base: ModelParams):
        J = self.J
        allj = list(range(J))
        models, tags = [], []
        for typ in self.types:
            if self.floating and EFFECTS[typ].per_joint:
                # On the floor the joints couple through the base: an effect applied to every joint
                # at once moves the whole posture, so each joint is screened on its own (fewer values).
                for v in FLOATING_GRID[typ]:
                    for j in allj:
                        if typ == "torque_speed_limit":
                            m = fx.apply(base, typ, [j], [v[0] * self.limit[j], v[1]])
                        else:
                            m = fx.apply(base, typ, [j], [v])
                        models.append(m)
                        tags.append((typ, v, j))
                continue
            for v in GRID[typ]:
                if typ == "torque_speed_limit":
                    vals = np.stack([v[0] * self.limit, np.full(J, v[1])], 1).ravel()
                    m = fx.apply(base, typ, allj, vals)
                elif EFFECTS[typ].per_joint:
                    m = fx.apply(base, typ, allj, np.full(J, v))
                elif typ == "actuator_latency":
                    m = fx.apply(base, typ, allj, [v])
                elif typ == "payload":
                    m = fx.apply(base, typ, [], [v[0], v[1], 0.0, 0.0])
                else:
                    m = fx.apply(base, typ, [], np.atleast_1d(np.asarray(v, float)))
                models.append(m)
                tags.append((typ, v))
        return models, tags

    def screen(self, base: ModelParams, accepted_types: set[str]) -> tuple[list[Candidate], list[dict]]:
        models, tags = self._grid_models(base)
        res = self.evaluate([base] + models, self.real_screen)
        e = [excess(r, self.real_screen) for r in res]
        g2 = np.array([gap2(x) for x in e])
        jg = np.array([joint_gap2(x) for x in e])  # (1 + M, J)
        cands, notes = [], []
        joint_delta = self._joint_deltas(tags, jg)
        for typ in self.types:
            rows = [i + 1 for i, t in enumerate(tags) if t[0] == typ]
            if not rows:
                continue
            et = EFFECTS[typ]
            if self.floating and et.per_joint:
                vals = FLOATING_GRID[typ]
                tab = np.full((len(vals), self.J), np.inf)
                for r in rows:
                    t = tags[r - 1]
                    tab[vals.index(t[1]), t[2]] = g2[r]
                delta = g2[0] - tab.min(axis=0)
                best = np.argmin(tab, axis=0)
                dmax = delta.max()
                sel = [j for j in range(self.J) if delta[j] > MIN_EXCESS / self.J and delta[j] >= 0.3 * dmax]
                pred = float(delta[sel].sum()) if sel else 0.0
                if typ == "torque_speed_limit":
                    x0 = np.array([[vals[best[j]][0] * self.limit[j], vals[best[j]][1]] for j in sel]).ravel()
                else:
                    x0 = np.array([vals[best[j]] for j in sel], float)
                cand = Candidate(typ, sel, x0, pred)
            elif et.per_joint or typ == "actuator_latency":
                best = np.argmin(jg[rows], axis=0)          # (J,)
                delta = jg[0] - jg[rows].min(axis=0)         # per-joint improvement
                share = delta / np.maximum(jg[0], MIN_EXCESS)
                dmax = delta.max()
                sel = [j for j in range(self.J) if delta[j] > MIN_EXCESS and delta[j] >= 0.3 * dmax and share[j] > 0.2]
                if et.per_joint and len(sel) > 1:
                    sel = self._own_joints(typ, sel, joint_delta)
                pred = float(delta[sel].sum() / self.J * (len(SIGNALS) / (len(SIGNALS) + 0.5 * self.floating * 2))) if sel else 0.0
                if typ == "actuator_latency":
                    # one latency for every joint when that explains (nearly) as much as the joints
                    # picked one by one: joints that do not move show no lag either way
                    g_all = float(g2[0] - g2[rows].min())
                    allj = len(sel) >= int(0.75 * self.J) or (len(sel) > 1 and g_all >= 0.8 * pred)
                    if allj:
                        sel = list(range(self.J))
                        pred = max(pred, float(g2[0] - g2[rows].min()))
                    lat = [GRID[typ][best[j]] for j in sel] if sel else [0.0]
                    cand = Candidate(typ, sel, np.array([np.median(lat)]), pred, all_joints=allj)
                elif typ == "torque_speed_limit":
                    x0 = np.array([[GRID[typ][best[j]][0] * self.limit[j], GRID[typ][best[j]][1]] for j in sel]).ravel()
                    cand = Candidate(typ, sel, x0, pred)
                else:
                    cand = Candidate(typ, sel, np.array([GRID[typ][best[j]] for j in sel], float), pred)
            else:
                i = int(np.argmin(g2[rows]))
                pred = float(g2[0] - g2[rows][i])
                v = GRID[typ][i]
                x0 = np.array([v[0], v[1], 0.0, 0.0]) if typ == "payload" else np.atleast_1d(np.asarray(v, float))
                cand = Candidate(typ, [], x0, pred)
            notes.append({"type": typ, "joints": [self.robot.joint_names[j] for j in cand.joints],
                          "screen_improvement": cand.predicted, "gap2_base": float(g2[0])})
            if cand.predicted > MIN_EXCESS / self.J and (cand.joints or not (et.per_joint)) and typ not in accepted_types:
                cands.append(cand)
        cands.sort(key=lambda c: -c.predicted)
        return cands, notes

    def _joint_deltas(self, tags, jg) -> dict[str, np.ndarray]:
        """Per-joint type (fixed base): (J,) screening improvement of each joint's gap."""
        out = {}
        for typ in self.types:
            rows = [i + 1 for i, t in enumerate(tags) if t[0] == typ]
            if rows and EFFECTS[typ].per_joint and not self.floating:
                out[typ] = jg[0] - jg[rows].min(axis=0)
        return out

    @staticmethod
    def _own_joints(typ: str, sel: list[int], joint_delta: dict) -> list[int]:
        """The joints of a multi-joint candidate that no other per-joint type explains better at
        screening (a joint with a different fault is ranked alike by a type that partly mimics
        it); all of ``sel`` if none would be left."""
        mine = joint_delta[typ]
        keep = [j for j in sel if all(d[j] <= mine[j] for t, d in joint_delta.items() if t != typ)]
        return keep or sel

    # -- fitting ------------------------------------------------------------------------------
    def fit(self, base: ModelParams, c: Candidate) -> Candidate:
        et = EFFECTS[c.type]
        idx = c.joints if (et.per_joint or c.type == "actuator_latency") else []
        if c.type == "actuator_latency":
            steps = np.arange(0, MAX_DELAY + 1)
            models = [fx.apply(base, c.type, idx, [s * fx.DT]) for s in steps]
            g2 = self.gap2_of(models, self.real_cma)
            i = int(np.argmin(g2))
            c.values, c.fit_gap2, c.evals = np.array([steps[i] * fx.DT]), float(g2[i]), len(steps)
            ok = steps[g2 <= g2[i] + 0.1 * (np.median(g2) - g2[i])]
            c.spread = np.array([ok.std() * fx.DT if len(ok) > 1 else fx.DT / 2])
            return c
        bounds = fx.unit_bounds(c.type, len(idx))
        to_phys = lambda u: np.array([b.from_unit(x) for b, x in zip(bounds, u)])
        x0 = np.array([b.to_unit(v) for b, v in zip(bounds, c.x0)])

        def f(U):
            return self.gap2_of([fx.apply(base, c.type, idx, to_phys(u)) for u in np.atleast_2d(U)], self.real_cma)

        o = self.opts
        n_dim = len(x0)
        maxiter = min(2 * o.cma_maxiter, o.cma_maxiter + 2 * (n_dim - 1))
        if et.per_joint and len(idx) > 1 and not self.floating:
            return self._fit_separable(base, c, idx, bounds)
        ub, fb, X, F = cma_fit(f, x0, 0.12, o.cma_popsize, maxiter, o.seed)
        ub, fb, _ = parabolic_refine(f, ub, fb, h=0.02)
        c.values, c.fit_gap2, c.evals = to_phys(ub), fb, len(F) + 2 * len(ub) + 2
        good = X[np.argsort(F)[: max(3, len(F) // 5)]]
        c.spread = np.array([to_phys(g) for g in good]).std(axis=0)
        return c

    @staticmethod
    def _group_of(c: Candidate) -> Candidate | None:
        """The group variant of a fitted one-parameter per-joint candidate on several joints: every
        joint at the median of the fitted values (one motor model on several joints, say). It
        competes on the holdout with the per-joint fit, charged for one parameter instead of one
        per joint."""
        et = EFFECTS[c.type]
        if not et.per_joint or len(et.params) != 1 or len(c.joints) < 2 or c.values is None:
            return None
        v = float(np.median(c.values))
        return Candidate(c.type, list(c.joints), np.full(len(c.joints), v), c.predicted, values=np.full(len(c.joints), v),
                         fit_gap2=c.fit_gap2, spread=c.spread, evals=0, shared=True)

    def prune(self, base: ModelParams, c: Candidate) -> Candidate:
        """Drop joints that a multi-joint candidate does not need: a joint stays only if putting it
        back to nominal loses at least 5% of the candidate's fit improvement (the coupled joints of
        one leg on the floor otherwise ride along)."""
        et = EFFECTS[c.type]
        if not et.per_joint or len(c.joints) < 2:
            return c
        k = len(et.params)
        vals = c.values.reshape(len(c.joints), k)
        g_base = float(self.gap2_of([base], self.real_cma)[0])
        gain = g_base - c.fit_gap2
        if gain <= 0:
            return c
        subsets = [[i for i in range(len(c.joints)) if i != drop] for drop in range(len(c.joints))]
        models = [fx.apply(base, c.type, [c.joints[i] for i in sub], vals[sub].ravel()) for sub in subsets]
        g = self.gap2_of(models, self.real_cma)
        keep = [i for i in range(len(c.joints)) if g[i] - c.fit_gap2 >= 0.05 * gain]
        if keep and len(keep) < len(c.joints):
            spread = c.spread.reshape(len(c.joints), -1) if c.spread is not None and c.spread.size == vals.size else None
            c.joints = [c.joints[i] for i in keep]
            c.values = vals[keep].ravel()
            if spread is not None:
                c.spread = spread[keep].ravel()
            c.fit_gap2 = float(self.gap2_of([fx.apply(base, c.type, c.joints, c.values)], self.real_cma)[0])
        return c

    def _fit_separable(self, base: ModelParams, c: Candidate, idx: list[int], bounds) -> Candidate:
        """One CMA-ES per joint, all joints in the same replays, each scored on its own joint's gap."""
        o = self.opts
        k = len(EFFECTS[c.type].params)
        jb = [bounds[i * k : (i + 1) * k] for i in range(len(idx))]
        x0s = [np.array([b.to_unit(v) for b, v in zip(jb[g], c.x0[g * k : (g + 1) * k])]) for g in range(len(idx))]
        phys = lambda g, u: np.array([b.from_unit(x) for b, x in zip(jb[g], u)])

        def f_groups(Xs):
            P = len(Xs[0])
            models = [fx.apply(base, c.type, idx, np.concatenate([phys(g, Xs[g][i]) for g in range(len(idx))]))
                      for i in range(P)]
            res = self.evaluate(models, self.real_cma)
            jg = np.array([joint_gap2(excess(r, self.real_cma)) for r in res])  # (P, J)
            return jg[:, idx]

        out = separable_cma(f_groups, x0s, 0.2, o.cma_popsize, 2 * o.cma_maxiter, o.seed)
        values = np.concatenate([phys(g, out[g][0]) for g in range(len(idx))])
        spread = []
        for g, (_, _, X, F) in enumerate(out):
            good = X[np.argsort(F)[: max(3, len(F) // 5)]]
            spread.append(np.array([phys(g, u) for u in good]).std(axis=0))
        c.values, c.spread = values, np.concatenate(spread)
        c.fit_gap2 = float(self.gap2_of([fx.apply(base, c.type, idx, values)], self.real_cma)[0])
        c.evals = sum(len(o_[3]) for o_ in out)
        return c

    def model_of(self, base, c: Candidate) -> ModelParams:
        return fx.apply(base, c.type, c.joints, c.values)

    def effect_dict(self, c: Candidate) -> dict:
        names = [self.robot.joint_names[j] for j in c.joints]
        e = fx.to_contract(c.type, names, c.values, c.all_joints)
        if c.shared:
            e["group"] = True  # one value fitted for all its joints
        return e

    # -- the loop -----------------------------------------------------------------------------
    def run(self) -> Result:
        o, log = self.opts, self.log
        log(f"{self.setup}: {len(self.fit_segs)} fit / {len(self.hold_segs)} holdout segments of "
            f"{o.seg_len * fx.DT:.1f} s; device {self.replayer.device}")
        (nom_fit,), nom_fit_tr = self.evaluate([self.nominal], self.real_fit, traces=True)
        (nom_hold,), nom_hold_tr = self.evaluate([self.nominal], self.real_hold, traces=True)
        e_nf, e_nh = excess(nom_fit, self.real_fit), excess(nom_hold, self.real_hold)
        G_nom_fit, G_nom_hold = gap(e_nf), gap(e_nh)
        floor2 = self._floor2(nom_hold)
        log(f"nominal gap: fit {G_nom_fit:.3f}, holdout {G_nom_hold:.3f} (noise units); "
            f"noise floor of the nominal model {np.sqrt(floor2):.3f}")

        # localization on the nominal fit replay
        r2 = self._residual2(nom_fit_tr, self.real_fit)
        masks = regimes(self.real_fit, self.floating, self.robot.joint_names)
        mismatch = localize(r2, self.real_fit, masks, self.robot.joint_names)

        base = self.nominal
        accepted, rejected, rounds = [], [], []
        g2_base_hold = gap2(e_nh)
        ssr_base_hold = nom_hold
        accepted_types: set[str] = set()
        last_scored: list = []
        for rnd in range(o.max_effects):
            # The bootstrap floor of a model that still misses an effect is inflated by that effect's
            # segment-to-segment spread, so it does not stop the search; only a model already within
            # MIN_EXCESS noise variances of the data does. The paired holdout test below decides.
            if g2_base_hold <= MIN_EXCESS:
                log(f"round {rnd + 1}: holdout gap within {MIN_EXCESS} noise variances; stop")
                break
            cands, notes = self.screen(base, accepted_types)
            rounds.append({"round": rnd + 1, "screening": notes})
            log(f"round {rnd + 1}: screening -> " + (", ".join(
                f"{c.type}{[self.robot.joint_names[j] for j in c.joints] if c.joints else ''} {c.predicted:.3f}"
                for c in cands[:5]) or "no candidate"))
            for c in cands[o.top_candidates :]:
                rejected.append({"type": c.type, "joints": [self.robot.joint_names[j] for j in c.joints],
                                 "holdout_improvement": 0.0, "fit_screen_improvement": round(c.predicted, 4),
                                 "reason": f"round {rnd + 1}: screening ranked it below the top {o.top_candidates} "
                                           f"(removes {c.predicted:.3f} of the squared fit gap at its best grid value); not fitted"})
            top = cands[: o.top_candidates]
            if not top:
                break
            for c in top:
                self.fit(base, c)
                self.prune(base, c)
                log(f"  fitted {c.type} {self.effect_dict(c)['params']} fit gap^2 {c.fit_gap2:.3f}")
            top = top + [g for g in (self._group_of(c) for c in top) if g is not None]
            scored = self._score_on_holdout(base, top, rnd, g2_base_hold, ssr_base_hold, e_nh, G_nom_hold)
            last_scored = scored
            winner = self._pick_winner(scored, rnd, g2_base_hold, rejected)
            if winner is None:
                log(f"round {rnd + 1}: no candidate passes the holdout test; stop")
                break
            c, rh, d, sd, g2c, imp = winner
            base = self.model_of(base, c)
            accepted.append({"cand": c, "improvement": float(imp), "d2": d, "sd": sd, "round": rnd + 1})
            accepted_types.add(c.type)
            ssr_base_hold, g2_base_hold = rh, g2c
            log(f"round {rnd + 1}: accepted {c.type} (holdout improvement {imp:.1%}, d={d:.3f}, sd={sd:.3f})")

        discovered, base = self._discover(base, ssr_base_hold, g2_base_hold, e_nh, G_nom_hold, last_scored, rejected)
        accepted, discovered = self._prefer_discovered(accepted, discovered, e_nh, G_nom_hold, rejected)
        base, accepted, discovered = self._backward(accepted, discovered, e_nh, G_nom_hold, rejected)

        # final evaluation
        (cal_fit,), cal_fit_tr = self.evaluate([base], self.real_fit, traces=True)
        (cal_hold,), cal_hold_tr = self.evaluate([base], self.real_hold, traces=True)
        e_cf, e_ch = excess(cal_fit, self.real_fit), excess(cal_hold, self.real_hold)
        noise_floor = float(np.sqrt(self._floor2(cal_hold)))
        dist = self._distributional({"nominal": nom_hold_tr, "calibrated": cal_hold_tr})
        effects_out = []
        for a in sorted(accepted, key=lambda a: -a["improvement"]):
            e = self.effect_dict(a["cand"])
            e["holdout_improvement"] = round(max(0.0, min(1.0, a["improvement"])), 4)
            e["holdout_improvement_beyond_others"] = a["beyond_others"]
            e["evidence"] = self._evidence(a, mismatch)
            effects_out.append(e)
        for entry in discovered:
            for e in entry["effects"]:
                e["holdout_improvement_beyond_others"] = entry["beyond_others"]
                effects_out.append(e)
        effects_out.sort(key=lambda e: -e["holdout_improvement"])
        torque = self._discovery.samples(base) if not self.floating else None
        left = unexplained(self, cal_hold, cal_hold_tr, e_nh, base, torque)
        diagnosis = self._diagnosis(G_nom_fit, G_nom_hold, e_cf, e_ch, noise_floor, dist, mismatch, effects_out,
                                    rejected, left)
        extra = {
            "e": {"nominal": {"fit": e_nf, "holdout": e_nh}, "calibrated": {"fit": e_cf, "holdout": e_ch}},
            "sigma": self.sigma, "accepted": accepted, "rounds": rounds,
            "traces": {"nominal": nom_hold_tr, "calibrated": cal_hold_tr}, "real_hold": self.real_hold,
            "hold_segs": self.hold_segs, "trials": self.trials, "joint_names": self.robot.joint_names,
            "distributional": dist, "seconds": time.perf_counter() - self.t_start, "world_steps": self.replayer.world_steps,
            "setup": self.setup, "nominal_params": self.nominal, "calibrated_params": base,
        }
        log(f"done in {extra['seconds']:.0f} s ({self.replayer.world_steps / 1e6:.2f} M world-steps): "
            f"holdout gap {G_nom_hold:.3f} -> {gap(e_ch):.3f}; effects: {[e['type'] for e in effects_out] or 'none'}")
        return Result(diagnosis, extra)

    def _score_on_holdout(self, base, top, rnd: int, g2_base_hold: float, ssr_base_hold, e_nh, G_nom_hold: float):
        """Each fitted candidate of ``top`` on the holdout, best penalized score first: (score, cand,
        holdout ssr, squared-gap improvement d, its bootstrap sd and 0.5 % quantile, squared gap,
        share of the nominal gap removed)."""
        o = self.opts
        res = self.evaluate([self.model_of(base, c) for c in top], self.real_hold)
        rng = np.random.default_rng(o.seed + rnd)
        S = len(self.hold_segs)
        sels = [rng.integers(0, S, S) for _ in range(400)]
        g2_nom_h = max(gap2(e_nh), 1e-9)
        scored = []
        for c, rh in zip(top, res):
            g2c = gap2(excess(rh, self.real_hold))
            d = g2_base_hold - g2c
            boots = np.array([gap2(excess(ssr_base_hold, self.real_hold, s)) - gap2(excess(rh, self.real_hold, s)) for s in sels])
            sd = float(boots.std())
            lo = float(np.quantile(boots, 0.005))
            n_par = self._n_params(c)
            score = d / g2_nom_h - PARAM_PENALTY * n_par
            G_before, G_after = np.sqrt(max(g2_base_hold, 0)), np.sqrt(max(g2c, 0))
            scored.append((score, c, rh, d, sd, lo, g2c, (G_before - G_after) / max(G_nom_hold, 1e-9)))
        scored.sort(key=lambda t: -t[0])
        return scored

    def _pick_winner(self, scored, rnd: int, g2_base_hold: float, rejected: list[dict]):
        """The best candidate that passes the holdout test, as (cand, ssr, d, sd, g2, improvement),
        or None; every other candidate goes to ``rejected`` with its reasons."""
        winner = None
        for score, c, rh, d, sd, lo, g2c, imp in scored:
            reasons = []
            if lo <= 0:
                reasons.append(f"holdout improvement {d:.4f} of the squared gap is not significant: its 99.5% "
                               f"bootstrap lower bound over segments is {lo:.4f}")
            f2c = self._floor2(rh)
            if d <= f2c:
                reasons.append(f"improvement {d:.4f} below the squared noise floor {f2c:.4f}")
            if d < MIN_SHARE * g2_base_hold:
                reasons.append(f"removes only {d / max(g2_base_hold, 1e-9):.0%} of the current squared holdout gap")
            if winner is None and not reasons and score > 0:
                winner = (c, rh, d, sd, g2c, imp)
                continue
            if not reasons:
                reasons.append(f"a better-scoring effect ({winner[0].type if winner else '?'}) explains the same gap "
                               f"(penalized score {score:.3f})")
            e = self.effect_dict(c)
            rejected.append({"type": c.type, "joints": e["joints"], "params": e["params"],
                             "holdout_improvement": round(float(imp), 4), "score": round(float(score), 4),
                             "reason": f"round {rnd + 1}: " + "; ".join(reasons)})
        return winner

    def _diagnosis(self, G_nom_fit, G_nom_hold, e_cf, e_ch, noise_floor, dist, mismatch, effects_out, rejected,
                   left) -> dict:
        """diagnosis.json (the contract's fields, then the distributional summary)."""
        o = self.opts
        return {
            "format_version": FORMAT_VERSION,
            "robot": self.robot.name,
            "recordings": self.split,
            "metric": {
                "name": "aligned excess RMS error in sensor-noise units: segments of "
                        f"{o.seg_len * fx.DT:.1f} s replayed from the recorded state, sqrt(mean over signals "
                        "(joint position, velocity, effort) and joints of (MSE / noise variance - 1))",
                "nominal": {"fit": round(G_nom_fit, 5), "holdout": round(G_nom_hold, 5)},
                "calibrated": {"fit": round(gap(e_cf), 5), "holdout": round(gap(e_ch), 5)},
                "noise_floor": round(noise_floor, 5),
                "noise_floor_method": "sqrt of max(3 x bootstrap sd over holdout segments of the squared gap of the "
                                      f"calibrated model, {MIN_EXCESS} noise variances)",
            },
            "distributional": {
                "name": "holdout, time-alignment free: W1 per signal and joint over all samples (in sensor-noise "
                        "units), and sliced W1 per joint on standardized (q, qd, tau, q_cmd - q); means over joints",
                "mmd": "squared MMD, unbiased estimator, Gaussian kernel exp(-|x - y|^2 / (2 h^2)) with h the median "
                       "pairwise distance of the recorded sample (median heuristic), features standardized by the "
                       "recorded std: mmd2_mean per joint on (q, qd, tau, q_cmd - q), window_mmd2 on multi-joint "
                       f"windows of (q, qd, tau) of every joint at t and t + {WINDOW_STEPS * fx.DT * 1e3:.0f} ms",
                **{m: {"w1_mean": {CONTRACT_NAME[k]: round(float(np.mean(v)), 4) for k, v in d["w1"].items()},
                       "sliced_w1_mean": round(float(np.mean(d["sliced_w1"])), 4),
                       "mmd2_mean": round(float(np.nanmean(d["mmd2"])), 5),
                       "window_mmd2": round(float(d["window_mmd2"]), 5)} for m, d in dist.items()},
            },
            "mismatch": [{k: r[k] for k in ("signal", "joint", "regime", "score")} for r in mismatch],
            "effects": effects_out,
            "rejected": rejected,
            "excluded_samples": self.excluded_samples,
            "unexplained": left,
            "unexplained_by_library": self.unexplained_by_library,
        }

    def _discover(self, base, ssr_hold, g2_hold: float, e_nh, G_nom_hold: float, last_scored, rejected,
                  force: bool = False):
        """After the library: a discovered torque correction on the worst joints, if it passes the
        holdout test and no library effect of the last round removes as much; returns (its
        laws and contract effects, as ``[{"laws", "effects"}]``, the model with it) or ([], base). It is tried when the library leaves
        an ``unexplained`` row (kept in ``self.unexplained_by_library``), or with ``force``. Fixed
        base only (the inverse dynamics of a floating base needs the contact forces)."""
        self._discovery = Discovery(self)
        self.unexplained_by_library = []
        if self.floating:
            return [], base
        if g2_hold > MIN_EXCESS:
            traces = self.evaluate([base], self.real_hold, traces=True)[1]
            self.unexplained_by_library = unexplained(self, ssr_hold, traces, e_nh, base,
                                                      self._discovery.samples(base))
        if not (self.unexplained_by_library or force):
            return [], base
        proposal, why = self._discovery.propose(base, ssr_hold)
        if proposal is None:
            rejected.append({"type": "torque_correction", "joints": [], "holdout_improvement": 0.0,
                             "reason": f"discovery: {why}"})
            self.log(f"discovery: {why}")
            return [], base
        laws, model, _ = proposal
        (rh,) = self.evaluate([model], self.real_hold)
        g2c = gap2(excess(rh, self.real_hold))
        d = g2_hold - g2c
        boots = self._paired_boots(ssr_hold, rh)
        sd, lo = float(boots.std()), float(np.quantile(boots, 0.005))
        imp = (np.sqrt(max(g2_hold, 0)) - np.sqrt(max(g2c, 0))) / max(G_nom_hold, 1e-9)
        n_terms = sum(law.n_terms for law in laws.values())
        reasons = []
        if lo <= 0:
            reasons.append(f"holdout improvement {d:.4f} not significant (99.5% bootstrap lower bound {lo:.4f})")
        if d <= self._floor2(rh):
            reasons.append(f"improvement {d:.4f} below the squared noise floor {self._floor2(rh):.4f}")
        if d < MIN_SHARE * g2_hold:
            reasons.append(f"removes only {d / max(g2_hold, 1e-9):.0%} of the current squared holdout gap")
        if d / max(gap2(e_nh), 1e-9) - PARAM_PENALTY * n_terms <= 0:
            reasons.append(f"its {n_terms} terms cost more than they explain")
        lib = max(last_scored, key=lambda t: t[3], default=None)
        if lib is not None and lib[3] >= d:
            reasons.append(f"the library effect {lib[1].type} explains as much of the holdout gap ({lib[3]:.4f} >= {d:.4f})")
        effects = self._discovery.contract(laws, imp, d, sd)
        if reasons:
            for e in effects:
                rejected.append({"type": e["type"], "joints": e["joints"], "params": e["params"],
                                 "holdout_improvement": round(float(imp), 4), "reason": "discovery: " + "; ".join(reasons)})
            self.log("discovery: rejected " + ", ".join(e["type"] for e in effects) + ": " + "; ".join(reasons))
            return [], base
        self.log("discovery: accepted " + ", ".join(f"{e['type']} {e['params']}" for e in effects)
                 + f" (holdout improvement {imp:.1%})")
        return [{"laws": laws, "effects": effects}], model

    @staticmethod
    def _n_params(c: Candidate) -> int:
        return EFFECTS[c.type].n_params(c.joints) if c.type != "actuator_latency" and not c.shared else 1

    def _prefer_discovered(self, accepted: list[dict], discovered: list[dict], e_nh, G_nom_hold: float,
                           rejected: list[dict]):
        """A library effect accepted on a joint that the discovered law also acts on may only have
        stood in for part of that law (dry friction for a drag, say). For each such effect: drop
        it, fit the law again from the model without it, and keep whichever model has the better
        penalized holdout score (improvement over the nominal squared gap minus ``PARAM_PENALTY``
        per parameter or term; the law must score higher). Without a discovered law, the library
        effects on the worst joints the library leaves unexplained are tried the same way (a motor
        strength standing in for a load-dependent friction, say). Returns (accepted, discovered)."""
        if self.floating or not (discovered or self.unexplained_by_library):
            return accepted, discovered
        g2_nom = max(gap2(e_nh), 1e-9)
        if discovered:
            joints = set(discovered[0]["laws"])
        else:
            (ssr_now,) = self.evaluate([self._build(accepted, [])], self.real_hold)
            joints = set(self._discovery.worst_joints(ssr_now))
        for a in list(accepted):
            c = a["cand"]
            if c.all_joints or not set(c.joints) & joints:
                continue
            others = [o for o in accepted if o is not a]
            without = self._build(others, [])
            (ssr0,) = self.evaluate([without], self.real_hold)
            proposal, _ = self._discovery.propose(without, ssr0)
            if proposal is None:
                continue
            laws, alt, _ = proposal
            r_cur, r_alt = self.evaluate([self._build(accepted, discovered), alt], self.real_hold)
            terms = lambda ls: sum(law.n_terms for law in ls.values())
            n_cur = (terms(discovered[0]["laws"]) if discovered else 0) + sum(self._n_params(o["cand"]) for o in accepted)
            n_alt = terms(laws) + sum(self._n_params(o["cand"]) for o in others)
            score = lambda r, n: (g2_nom - gap2(excess(r, self.real_hold))) / g2_nom - PARAM_PENALTY * n
            if score(r_alt, n_alt) <= score(r_cur, n_cur):
                continue
            g2_0, g2_alt = gap2(excess(ssr0, self.real_hold)), gap2(excess(r_alt, self.real_hold))
            imp = (np.sqrt(max(g2_0, 0)) - np.sqrt(max(g2_alt, 0))) / max(G_nom_hold, 1e-9)
            sd = float(self._paired_boots(ssr0, r_alt).std())
            effects = self._discovery.contract(laws, imp, g2_0 - g2_alt, sd)
            self.log(f"discovery: {effects[0]['type']} alone replaces {c.type} (penalized holdout score "
                     f"{score(r_alt, n_alt):.3f} > {score(r_cur, n_cur):.3f})")
            e = self.effect_dict(c)
            rejected.append({"type": c.type, "joints": e["joints"], "params": e["params"],
                             "holdout_improvement": round(float(a["improvement"]), 4),
                             "reason": f"accepted in round {a['round']}, then replaced: the discovered "
                                       f"{effects[0]['type']} fitted without it explains the holdout better per "
                                       f"parameter (penalized score {score(r_alt, n_alt):.3f} > "
                                       f"{score(r_cur, n_cur):.3f})"})
            accepted, discovered = others, [{"laws": laws, "effects": effects}]
        return accepted, discovered

    def _build(self, accepted: list[dict], discovered: list[dict], skip: int | None = None) -> ModelParams:
        """The nominal model with the accepted library effects and the discovered correction,
        leaving out the effect number ``skip`` (library first, then discovered)."""
        m = self.nominal
        for i, a in enumerate(accepted):
            if i != skip:
                m = self.model_of(m, a["cand"])
        for i, e in enumerate(discovered, start=len(accepted)):
            if i != skip:
                m = self._discovery.model(m, e["laws"])
        return m

    def _backward(self, accepted: list[dict], discovered: list[dict], e_nh, G_nom_hold: float, rejected: list[dict]):
        """What each accepted effect adds beyond all the others on the holdout: the full model
        against the full model without it, in one replay. An effect whose own addition is not
        significant (99.5% bootstrap lower bound <= 0) or is below the noise floor is dropped
        (weakest first) and the others are measured again. Returns (model, accepted, discovered),
        each entry with ``beyond_others`` (share of the nominal holdout gap it alone removes)."""
        while True:
            n = len(accepted) + len(discovered)
            full = self._build(accepted, discovered)
            if n == 0:
                return full, accepted, discovered
            res = self.evaluate([full] + [self._build(accepted, discovered, i) for i in range(n)], self.real_hold)
            g2_full = gap2(excess(res[0], self.real_hold))
            floor2 = self._floor2(res[0])
            adds, weak = [], []
            for i in range(n):
                g2_without = gap2(excess(res[1 + i], self.real_hold))
                lo = float(np.quantile(self._paired_boots(res[1 + i], res[0]), 0.005))
                adds.append((np.sqrt(max(g2_without, 0)) - np.sqrt(max(g2_full, 0))) / max(G_nom_hold, 1e-9))
                if n > 1 and (lo <= 0 or g2_without - g2_full <= floor2):
                    weak.append((g2_without - g2_full, i, lo))
            if not weak:
                for i, entry in enumerate(accepted + discovered):
                    entry["beyond_others"] = round(float(max(0.0, min(1.0, adds[i]))), 4)
                return full, accepted, discovered
            d, i, lo = min(weak)
            entry = (accepted + discovered)[i]
            typ = entry["cand"].type if i < len(accepted) else entry["effects"][0]["type"]
            self.log(f"backward: dropped {typ}, which adds {d:.4f} of the squared holdout gap beyond the others")
            rejected.append({"type": typ, "joints": [], "holdout_improvement": round(float(adds[i]), 4),
                             "reason": f"accepted in its round, but beyond the other effects it adds only {d:.4f} "
                                       f"of the squared holdout gap (99.5% bootstrap lower bound {lo:.4f}, noise "
                                       f"floor {floor2:.4f})"})
            if i < len(accepted):
                accepted = accepted[:i] + accepted[i + 1 :]
            else:
                discovered = discovered[: i - len(accepted)] + discovered[i - len(accepted) + 1 :]

    def _paired_boots(self, ssr_a, ssr_b, n: int = 400) -> np.ndarray:
        """(n,) bootstrap over holdout segments of the squared-gap difference a - b."""
        rng = np.random.default_rng(self.opts.seed + 97)
        S = len(self.hold_segs)
        sels = [rng.integers(0, S, S) for _ in range(n)]
        return np.array([gap2(excess(ssr_a, self.real_hold, s)) - gap2(excess(ssr_b, self.real_hold, s)) for s in sels])

    def _distributional(self, traces: dict) -> dict:
        segs = self.hold_segs
        L = self.opts.seg_len
        cmd_q = np.stack([self.trials[sg.trial].cmd[sg.start : sg.start + L, : self.J] for sg in segs])
        idx = np.arange(len(segs))
        return {name: distributional(tr, self.real_hold, idx, cmd_q) for name, tr in traces.items()}

    def _floor2(self, ssr_hold) -> float:
        """Squared gap that segment-to-segment variation alone can produce for this model."""
        boot = bootstrap_gaps([ssr_hold], self.real_hold, 200, self.opts.seed)[:, 0] ** 2
        return max(3.0 * float(np.std(boot)), MIN_EXCESS)

    def _residual2(self, tr, real) -> dict[str, np.ndarray]:
        out = {}
        for key in real.signals:
            s = tr[key].detach().cpu().numpy().astype(np.float64)
            d = np.where(real.mask[key], s - np.nan_to_num(real.data[key]), 0.0)
            out[key] = d**2 / real.sigma[key] ** 2
        return out

    def _evidence(self, a, mismatch) -> str:
        c = a["cand"]
        et = EFFECTS[c.type]
        names = [self.robot.joint_names[j] for j in c.joints]
        rows = [m for m in mismatch if (m["joint"] in names if names and not c.all_joints else True)]
        where = ""
        if rows:
            r = rows[0]
            where = f"The nominal model's largest mismatch there was {r['signal']} of {r['joint'] or 'the base'} in " \
                    f"{r['regime']} ({r['score']:.1f}x the sensor noise). "
        nominal = self._nominal_text(c)
        return (f"{where}{c.type.replace('_', ' ')} ({et.signature}) fitted to {self._value_text(c)}{nominal}; "
                f"it removes {a['improvement']:.0%} of the nominal holdout gap, {a['d2'] / max(a['sd'], 1e-9):.0f} "
                f"bootstrap sd above zero.")

    def _value_text(self, c) -> str:
        e = self.effect_dict(c)
        return ", ".join(f"{k} {v}" for k, v in round_floats(e["params"]).items())

    def _nominal_text(self, c) -> str:
        attr = {"coulomb_friction": "frictionloss", "viscous_damping": "damping", "armature": "armature"}.get(c.type)
        if attr is None:
            return ""
        nom = getattr(self.nominal, attr)[c.joints]
        return f" (nominal {', '.join(f'{v:.3g}' for v in nom)})"


def round_floats(x, digits: int = 4):
    """``x`` (nested dicts/lists) with every float rounded to ``digits`` significant digits."""
    if isinstance(x, dict):
        return {k: round_floats(v, digits) for k, v in x.items()}
    if isinstance(x, list):
        return [round_floats(v, digits) for v in x]
    if isinstance(x, float):
        return float(f"{x:.{digits}g}")
    return x


def calibrate(fit_paths, holdout_paths=None, robot_name=None, opts: Options | None = None, log=print) -> Result:
    # Replays need no gradients; scoped so that a caller's autograd state is left as it was.
    with torch.no_grad():
        return Calibrator(fit_paths, holdout_paths, robot_name, opts, log).run()
