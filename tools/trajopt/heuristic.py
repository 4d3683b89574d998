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
  (damped Newton on the CasADi kinematics, each node started from the previous node's joints),
  exactly the default pose at the first and last node. The node chain is one CasADi function,
  compiled once per machine (``compiled.compiled_function``): the Python loop it replaced was most of
  the heuristic's time, and every optimizing setup pays the heuristic (the cost's reference).
* Forces: m (a + g) shared among the feet in contact.

The guess satisfies the start and landing conditions exactly (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .buffered import Buffered
from .command import JumpCommand
from .compiled import compiled_function
from .model import GRAVITY, TrajoptModel, euler_zyx_to_matrix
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


_DAMPING = 1e-4  # of the leg IK's normal equations, J^T J + _DAMPING I
IK_ITERATIONS = 20  # most damped Newton steps per node
IK_TOL = 1e-5  # m, largest foot error at which the IK stops


def _ik_function(model: TrajoptModel) -> ca.Function:
    """(q0 (12,), feet_b (3, 4) in the base frame) -> joints placing the feet there: damped Newton
    from ``q0``, clipped to the joint box, stopping once every foot is within ``IK_TOL``.

    The stop is a chain of conditionals (step m runs only when step m - 1 left an error), so a node
    costs the steps it needs, as a Python loop with a break would, in compiled code."""
    q, target = ca.SX.sym("q", model.n_joints), ca.SX.sym("feet_b", 3, 4)
    feet, jac = model.feet_jac_fn(q)
    err = target - feet
    check = ca.Function("ik_check", [q, target], [ca.mmax(ca.fabs(err)) >= IK_TOL, err, jac])
    e, j = ca.SX.sym("err", 3, 4), ca.SX.sym("jac", 3, 12)
    steps = []
    for leg in range(4):  # the legs are independent: four 3x3 normal equations
        jl = j[:, 3 * leg: 3 * leg + 3]
        steps.append(ca.solve(jl.T @ jl + _DAMPING * ca.DM.eye(3), jl.T @ e[:, leg]))
    q_next = ca.fmin(ca.fmax(q + ca.vertcat(*steps), model.q_lower), model.q_upper)
    update = ca.Function("ik_update", [q, e, j], [q_next])
    qm, tm, em, jm = ca.MX.sym("q", model.n_joints), ca.MX.sym("feet_b", 3, 4), ca.MX.sym("err", 3, 4), ca.MX.sym("jac", 3, 12)
    rest = ca.Function(f"ik_{IK_ITERATIONS}", [qm, tm], [qm])  # after the last step: no check
    for m in range(IK_ITERATIONS - 1, -1, -1):
        stop = ca.Function(f"ik_stop_{m}", [qm, tm, em, jm], [qm])
        step = ca.Function(f"ik_step_{m}", [qm, tm, em, jm], [rest(update(qm, em, jm), tm)])
        branch = ca.Function.conditional(f"ik_branch_{m}", [stop, step], stop)
        go, err_m, jac_m = check(qm, tm)
        rest = ca.Function(f"ik_{m}", [qm, tm], [branch(go, qm, tm, err_m, jac_m)])
    return rest


def _feet_chain_function(model: TrajoptModel, schedule: Schedule) -> ca.Function:
    """(c (3, N+1), rpy (3, N+1), feet_start (3, 4), feet_end (3, 4)) -> (p_ref, q_guess, p_guess),
    each (12, N+1): the feet references and the joint / foot guesses, node by node.

    Feet in contact stay on their start footprint until the flight and on the landing footprint
    after it; feet in the air sit at the default pose's place under the moving body. Each node's
    joints come from the IK started at the previous node's, and the body's position from the CoM
    offset of the previous node's joints (the same chain as a loop over nodes, one call)."""
    contact, n = schedule.contact(), schedule.n_intervals
    first_flight = schedule.first_node("flight")
    feet_b_default = ca.DM(_default_pose(model)[0])
    ik = _ik_function(model)
    c, rpy = ca.MX.sym("c", 3, n + 1), ca.MX.sym("rpy", 3, n + 1)
    feet_start, feet_end = ca.MX.sym("feet_start", 3, 4), ca.MX.sym("feet_end", 3, 4)
    q_default = ca.DM(model.q_default)
    q_prev, com_prev = q_default, model.com_fn(q_default)
    touched_down = [False] * 4
    p_ref, q_guess, p_guess = [], [], []
    for k in range(n + 1):
        rot = euler_zyx_to_matrix(rpy[:, k])
        base = c[:, k] - rot @ com_prev
        targets = []
        for i in range(4):
            touched_down[i] = touched_down[i] or bool(contact[k, i] and k >= first_flight)
            if contact[k, i]:
                targets.append(feet_end[:, i] if touched_down[i] else feet_start[:, i])
            else:
                targets.append(base + rot @ feet_b_default[:, i])
        targets = ca.horzcat(*targets)
        p_ref.append(ca.vec(targets))
        q = q_default if k in (0, n) else ik(q_prev, rot.T @ (targets - ca.repmat(base, 1, 4)))
        com_prev = model.com_fn(q)  # also the next node's starting CoM offset
        base = c[:, k] - rot @ com_prev
        q_guess.append(q)
        p_guess.append(ca.vec(ca.repmat(base, 1, 4) + rot @ model.feet_fn(q)))
        q_prev = q
    return ca.Function("heuristic_feet_chain", [c, rpy, feet_start, feet_end],
                       [ca.horzcat(*p_ref), ca.horzcat(*q_guess), ca.horzcat(*p_guess)])


def _feet_chain(model: TrajoptModel, schedule: Schedule) -> Buffered:
    """``_feet_chain_function`` compiled (cached library; interpreted without a C compiler) and
    buffered, cached per model, schedule and joint box (``initialize`` takes 0.9-1.5 ms with it
    against 6.9-7.9 ms for the same chain as a Python loop over the nodes, on a 2-core Xeon @ 2.00GHz)."""
    key = (schedule, model.q_default.tobytes(), model.q_lower.tobytes(), model.q_upper.tobytes())
    cache = model.__dict__.setdefault("_feet_chains", {})
    if key not in cache:
        fn = _feet_chain_function(model, schedule)
        cache[key] = Buffered(compiled_function(fn) or fn)
    return cache[key]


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

    # every node at once: the nodes' phases are by time (push, ballistic flight, landing)
    c = np.empty((3, n + 1))
    v = np.empty((3, n + 1))
    push = t <= t_push
    flight = ~push & (t <= t_td)
    land = ~(push | flight)
    zero = np.zeros((3, 1))
    c[:, push], v[:, push] = _hermite(c_start[:, None], zero, c_to[:, None], v_to[:, None], t_push, t[push])
    s = t[flight] - t_push
    fall = np.array([0.0, 0.0, GRAVITY])[:, None]
    c[:, flight] = c_to[:, None] + v_to[:, None] * s - 0.5 * fall * s**2
    v[:, flight] = v_to[:, None] - fall * s
    c[:, land], v[:, land] = _hermite(c_td[:, None], v_td[:, None], c_end[:, None], zero, t_land,
                                      np.minimum(t[land] - t_td, t_land))
    c[:, -1], v[:, -1] = c_end, 0.0

    s = np.clip(t / t_td, 0, 1)
    yaw = cmd.yaw + (cmd.final_yaw - cmd.yaw) * (3 * s**2 - 2 * s**3)
    rpy = np.vstack([np.zeros(n + 1), np.zeros(n + 1), yaw])

    # forces: m (a + g) shared among the feet in contact, none pulling (fz >= 0)
    in_contact = contact[:n]  # (N, 4)
    share = model.mass * (np.diff(v, axis=1) / dt + fall) / np.maximum(in_contact.sum(1), 1)  # (3, N)
    share[2] = np.maximum(share[2], 0.0)
    f = (in_contact.T[:, None, :] * share[None]).reshape(12, n)  # foot i: rows 3i..3i+2

    # feet references and joint guesses (the node chain, compiled)
    chain = _feet_chain(model, schedule)
    for i, value in enumerate((c, rpy, feet_start, feet_end)):
        chain.set(i, value)
    p_ref, q_guess, p_guess = (out.reshape(12, n + 1, order="F").copy() for out in chain.run())

    qd_guess = np.diff(q_guess, axis=1) / dt
    q_ref = np.repeat(model.q_default[:, None], n + 1, axis=1)
    zeros_L = np.zeros((3, n + 1))
    reference = Trajectory(dt, contact, c, v, zeros_L, rpy, q_ref, f, p_ref, np.zeros((12, n)))
    guess = Trajectory(dt, contact, c.copy(), v.copy(), zeros_L.copy(), rpy.copy(), q_guess, f.copy(), p_guess, qd_guess)
    return Heuristic(reference, guess, durations, c_start, c_end, feet_start, feet_end)
