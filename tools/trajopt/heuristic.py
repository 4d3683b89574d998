"""Heuristic initializer: reference trajectories and the initial guess from a jump command.

* Timing: a ballistic flight whose apex clears the obstacle with the legs tucked
  (``TUCK_DEPTH`` below the CoM), at least ``MIN_FLIGHT`` long; a push-off and a landing phase of
  fixed duration; the horizontal speed is the one that covers ``jump`` with constant-acceleration
  push and landing.
* CoM: cubic Hermite from rest to the take-off state, the ballistic arc, cubic Hermite from the
  touch-down state to rest at ``jump``.
* Heading: smoothstep from ``yaw`` to ``final_yaw`` between the start and the touch-down; roll and
  pitch 0.
* Feet: the default footprint at the start and at the landing pose while in contact, the default
  foot positions under the moving body in flight; joints: leg inverse kinematics of those feet
  (damped Newton on the CasADi kinematics), exactly the default pose at the first and last node.
* Forces: m (a + g) shared among the feet in contact.

The guess satisfies the start and landing conditions exactly (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.linalg import _umath_linalg

from .command import JumpCommand
from .model import GRAVITY, TrajoptModel
from .schedule import Schedule

TUCK_DEPTH = 0.20  # m, lowest leg point below the CoM with the legs tucked in flight
CLEARANCE = 0.04  # m, extra apex clearance over the obstacle
TAKEOFF_RISE = 0.05  # m, CoM rise from standing to take-off (legs extended)
MIN_FLIGHT = 0.30  # s (0.24 s flights need 2 m/s take-offs for the long jumps, which the tracked rollout fell short of)
PUSH_TIME = 0.36  # s, all-feet push (0.22 s: legs reached their speed limit at take-off and the feet lost contact early in the rollout)
TAKEOFF_TIME = 0.06  # s, hind feet only (rear-last)
LANDING_TIME = 0.32  # s


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_rpy(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp = np.cos(r), np.sin(r), np.cos(p), np.sin(p)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    return rot_z(y) @ ry @ rx


@dataclass
class Trajectory:
    """A jump trajectory on the schedule's nodes (also the layout of a solution)."""

    dt: np.ndarray  # (N,) s
    contact: np.ndarray  # (N+1, 4) bool
    c: np.ndarray  # (3, N+1) CoM, m
    v: np.ndarray  # (3, N+1) CoM velocity (linear momentum / mass), m/s
    L: np.ndarray  # (3, N+1) angular momentum about the CoM, world axes, kg·m²/s
    rpy: np.ndarray  # (3, N+1) base roll, pitch, yaw (ZYX), rad
    q: np.ndarray  # (12, N+1) joints, rad
    f: np.ndarray  # (12, N) ground reaction forces, world axes, N (foot i: rows 3i..3i+2)
    p: np.ndarray  # (12, N+1) foot-sphere centres, world, m
    qd: np.ndarray  # (12, N) joint velocities, rad/s

    @property
    def times(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.dt)])

    def base_pos(self, model: TrajoptModel) -> np.ndarray:
        """(3, N+1) base-frame origin in the world from the CoM, orientation and joints."""
        out = np.zeros_like(self.c)
        for k in range(self.c.shape[1]):
            out[:, k] = self.c[:, k] - rot_rpy(self.rpy[:, k]) @ np.array(model.com_fn(self.q[:, k])).ravel()
        return out

    def to_dict(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in ("dt", "contact", "c", "v", "L", "rpy", "q", "f", "p", "qd")}


@dataclass
class Heuristic:
    reference: Trajectory
    guess: Trajectory
    durations: dict[str, float]
    c_start: np.ndarray  # (3,)
    c_end: np.ndarray  # (3,)
    feet_start: np.ndarray  # (3, 4) world
    feet_end: np.ndarray  # (3, 4) world


def _default_pose(model: TrajoptModel):
    """Feet (3, 4) and CoM (3,) of the default pose in the base frame, cached per model and
    ``q_default`` (two CasADi calls per use otherwise; read-only arrays)."""
    key = model.q_default.tobytes()
    cached = model.__dict__.get("_default_pose")
    if cached is None or cached[0] != key:
        feet_b = np.array(model.feet_fn(model.q_default))
        com_b = np.array(model.com_fn(model.q_default)).ravel()
        feet_b.flags.writeable = com_b.flags.writeable = False
        cached = model.__dict__["_default_pose"] = (key, feet_b, com_b)
    return cached[1], cached[2]


def standing_pose(model: TrajoptModel, xy, yaw: float):
    """CoM, base position and feet (3, 4) of the default pose standing with its CoM over ``xy``."""
    feet_b, com_b = _default_pose(model)
    rot = rot_z(yaw)
    base = np.zeros(3)
    base[2] = model.foot_radius - feet_b[2].mean()
    base[:2] = np.asarray(xy) - (rot @ com_b)[:2]
    return base + rot @ com_b, base, base[:, None] + rot @ feet_b


def timing(model: TrajoptModel, cmd: JumpCommand, schedule: Schedule):
    z0 = getattr(model, "_standing_com_z", None)
    if z0 is None:  # constant per model; cached because the warm-start network decodes with it per command
        z0 = model._standing_com_z = float(standing_pose(model, (0, 0), 0)[0][2])
    z_to = z0 + TAKEOFF_RISE
    apex = max(z_to + 0.02, cmd.height + TUCK_DEPTH + CLEARANCE if cmd.has_obstacle else 0.0)
    t_flight = max(MIN_FLIGHT, 2 * np.sqrt(2 * (apex - z_to) / GRAVITY))
    durations = {"push": PUSH_TIME, "takeoff": TAKEOFF_TIME, "flight": t_flight, "landing": LANDING_TIME}
    if not schedule.rear_last:
        durations["push"] += TAKEOFF_TIME
    t_push = durations["push"] + (durations["takeoff"] if schedule.rear_last else 0.0)
    return durations, t_push, z0, z_to


def _hermite(p0, v0, p1, v1, T, t):
    s = t / T
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    pos = h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1
    d00, d10, d01, d11 = (6 * s**2 - 6 * s) / T, 3 * s**2 - 4 * s + 1, (-6 * s**2 + 6 * s) / T, 3 * s**2 - 2 * s
    return pos, d00 * p0 + d10 * v0 + d01 * p1 + d11 * v1


class _Evaluator:
    """A CasADi function of one vector, evaluated through its buffer (``Function.buffer``): the same
    numbers as a call, without the ~30 us of argument and result conversion per call (1 us instead);
    the heuristic makes some 150 such calls per command. Outputs are dense arrays, overwritten by
    the next call."""

    def __init__(self, fn):
        self._buf, self._run = fn.buffer()
        self._arg = np.zeros(fn.size1_in(0) * fn.size2_in(0))
        self._buf.set_arg(0, memoryview(self._arg))
        self._nz, self._out, self._idx = [], [], []
        for i in range(fn.n_out()):
            sp = fn.sparsity_out(i)
            nz = np.zeros(sp.nnz())
            self._buf.set_res(i, memoryview(nz))
            self._nz.append(nz)
            # a dense output is a column-major view of its nonzeros (no copy per call)
            self._out.append(nz.reshape(sp.shape, order="F") if sp.is_dense() else np.zeros(sp.shape))
            rows, cols = sp.get_triplet()  # the nonzeros' order
            self._idx.append(None if sp.is_dense() else (np.asarray(rows), np.asarray(cols)))

    def __call__(self, x):
        self._arg[:] = x
        self._run()
        for nz, out, idx in zip(self._nz, self._out, self._idx):
            if idx is not None:
                out[idx] = nz
        return self._out


def _evaluator(model: TrajoptModel, name: str) -> _Evaluator:
    cache = model.__dict__.setdefault("_evaluators", {})
    if name not in cache:
        cache[name] = _Evaluator(getattr(model, name))
    return cache[name]


_DAMPING = 1e-4 * np.eye(3)


def _leg_ik(model: TrajoptModel, q0: np.ndarray, feet_b: np.ndarray, iters: int = 20) -> np.ndarray:
    """Joints placing the feet at ``feet_b`` (3, 4) in the base frame, damped Newton, clipped to the box."""
    q = q0.copy()
    damping = _DAMPING
    lo, hi = model.q_lower, model.q_upper
    feet_jac = _evaluator(model, "feet_jac_fn")
    for _ in range(iters):
        # feet and Jacobian in one casadi evaluation, the four legs' 3x3 solves in one batched call:
        # this loop is most of the heuristic's time
        feet, jac = feet_jac(q)
        err = feet_b - feet
        if np.abs(err).max() < 1e-5:
            break
        j = jac.reshape(3, 4, 3).transpose(1, 0, 2)  # (leg, 3, 3)
        jt = j.transpose(0, 2, 1)
        # np.linalg.solve's own gufunc (LAPACK gesv; the matrix is positive definite), without its
        # checks; np.clip as minimum(maximum()): the same numbers, a third of the time
        q += _umath_linalg.solve(jt @ j + damping, jt @ err.T[:, :, None], signature="dd->d")[..., 0].ravel()
        q = np.minimum(np.maximum(q, lo), hi)
    return q


def initialize(model: TrajoptModel, cmd: JumpCommand, schedule: Schedule) -> Heuristic:
    cmd.validate()
    durations, t_push, z0, z_to = timing(model, cmd, schedule)
    dt = schedule.time_steps(durations)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    n = len(dt)
    contact = schedule.contact()
    t_flight, t_land = durations["flight"], durations["landing"]
    t_td = t_push + t_flight  # touch-down time

    vx = cmd.jump / (t_push / 2 + t_flight + t_land / 2)
    vz = GRAVITY * t_flight / 2
    c_start, base0, feet_start = standing_pose(model, (0.0, 0.0), cmd.yaw)
    c_end, base_end, feet_end = standing_pose(model, cmd.landing_target(), cmd.final_yaw)
    c_to = np.array([c_start[0] + vx * t_push / 2, 0.0, z_to])
    v_to = np.array([vx, 0.0, vz])
    c_td = np.array([c_end[0] - vx * t_land / 2, 0.0, z_to])
    v_td = np.array([vx, 0.0, -vz])

    c = np.zeros((3, n + 1))
    v = np.zeros((3, n + 1))
    for k, tk in enumerate(t):
        if tk <= t_push:
            c[:, k], v[:, k] = _hermite(c_start, np.zeros(3), c_to, v_to, t_push, tk)
        elif tk <= t_td:
            s = tk - t_push
            c[:, k] = c_to + v_to * s + np.array([0, 0, -0.5 * GRAVITY * s**2])
            v[:, k] = v_to + np.array([0, 0, -GRAVITY * s])
        else:
            c[:, k], v[:, k] = _hermite(c_td, v_td, c_end, np.zeros(3), t_land, min(tk - t_td, t_land))
    c[:, -1], v[:, -1] = c_end, 0.0

    s = np.clip(t / t_td, 0, 1)
    yaw = cmd.yaw + (cmd.final_yaw - cmd.yaw) * (3 * s**2 - 2 * s**3)
    rpy = np.vstack([np.zeros(n + 1), np.zeros(n + 1), yaw])

    # forces: m (a + g) over the feet in contact
    f = np.zeros((12, n))
    for k in range(n):
        nc = contact[k].sum()
        if nc:
            a = (v[:, k + 1] - v[:, k]) / dt[k]
            share = model.mass * (a + np.array([0, 0, GRAVITY])) / nc
            share[2] = max(share[2], 0.0)
            for i in np.flatnonzero(contact[k]):
                f[3 * i: 3 * i + 3, k] = share

    # feet references and joint guesses
    feet_b_def = _default_pose(model)[0]
    touched_down = np.zeros(4, bool)
    p_ref = np.zeros((12, n + 1))
    q_guess = np.zeros((12, n + 1))
    p_guess = np.zeros((12, n + 1))
    q_prev = model.q_default.copy()
    com_fn, feet_fn = _evaluator(model, "com_fn"), _evaluator(model, "feet_fn")
    com_prev = com_fn(q_prev)[0].ravel().copy()
    first_flight, contact_l = schedule.first_node("flight"), contact.tolist()
    for k in range(n + 1):
        contact_k = contact_l[k]
        rot = rot_rpy(rpy[:, k])
        base = c[:, k] - rot @ com_prev
        airborne_before = k >= first_flight
        for i in range(4):
            if contact_k[i] and airborne_before:
                touched_down[i] = True
            if contact_k[i]:
                target = feet_end[:, i] if touched_down[i] else feet_start[:, i]
            else:
                target = base + rot @ feet_b_def[:, i]
            p_ref[3 * i: 3 * i + 3, k] = target
        if k == 0 or k == n:
            q = model.q_default.copy()
        else:
            desired_b = rot.T @ (p_ref.reshape(4, 3, -1)[:, :, k].T - base[:, None])
            q = _leg_ik(model, q_prev, desired_b)
        com_prev = com_fn(q)[0].ravel().copy()  # also the next node's starting CoM offset
        base = c[:, k] - rot @ com_prev
        q_guess[:, k] = q
        p_guess[:, k] = (base[:, None] + rot @ feet_fn(q)[0]).T.ravel()
        q_prev = q

    qd_guess = np.diff(q_guess, axis=1) / dt
    q_ref = np.repeat(model.q_default[:, None], n + 1, axis=1)
    zeros_L = np.zeros((3, n + 1))
    reference = Trajectory(dt, contact, c, v, zeros_L, rpy, q_ref, f, p_ref, np.zeros((12, n)))
    guess = Trajectory(dt, contact, c.copy(), v.copy(), zeros_L.copy(), rpy.copy(), q_guess, f.copy(), p_guess, qd_guess)
    return Heuristic(reference, guess, durations, c_start, c_end, feet_start, feet_end)
