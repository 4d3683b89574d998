"""Batched replay of recorded joint commands: many candidate models x data segments as worlds.

A recording becomes a ``Trial`` on the physics grid ``t_k = t_0 + k*dt`` (``t_0`` = first joint
state): the command each driver holds at every physics step (the latest one sent at or before
``t_k``), and the measured joint states (NaN where no sample falls on a step). A ``Segment`` is a
window of a trial. The ``Replayer`` runs (model, segment) pairs as the worlds of one MuJoCo Warp
``Simulation``: each world starts from the recorded state at the segment start (fixed base: the
joints; floating base: also the base pose from /base_pose, its velocity by finite differences and
the IMU gyro), its delay line pre-filled with the commands sent before, and replays the commands
through ``legged_lab.actuators.JointActuator`` (the training actuator) at the physics rate with the
recorded gains. Each world's candidate ``ModelParams`` reaches the model's per-world fields and the
actuator's per-world params through the effect catalogue (``legged_lab.effects``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import torch

from legged_lab.actuators import JointActuator
from legged_lab.effects import WorldModelFields, write_actuator_params
from legged_lab.sim.scene import SceneCfg, build_model, joint_indices
from legged_lab.sim.simulation import Simulation

from .effects import DT, ModelParams

log = logging.getLogger(__name__)

BURN_IN = 10  # physics steps at a segment start left out of the gap (initial-state noise)
Q0_WINDOW_S = 0.06  # s, smoothing window of the initial joint positions (see Replayer)
MAX_DELAY = 16  # physics steps of latency the replay can represent (32 ms at 500 Hz)


class ReplayError(ValueError):
    pass


@dataclass
class Trial:
    """One recording resampled onto the physics grid; N steps, J joints."""

    name: str
    setup: str
    t0: float
    cmd: np.ndarray      # (N, 5J) q, qd, tau_ff, kp, kd held at each step
    q: np.ndarray        # (N, J) measured, NaN off-sample
    qd: np.ndarray
    tau: np.ndarray
    has: np.ndarray      # (N,) bool, a joint-state sample at this step
    base_pos: np.ndarray | None = None    # (N, 3) interpolated mocap position
    base_quat: np.ndarray | None = None   # (N, 4)
    base_vel: np.ndarray | None = None    # (N, 3) world-frame linear velocity (finite differences)
    gyro: np.ndarray | None = None        # (N, 3) IMU angular velocity, NaN off-sample
    base_meas: np.ndarray | None = None   # (N, 3) mocap position at its own samples, NaN elsewhere

    @property
    def n(self) -> int:
        return len(self.has)


@dataclass(frozen=True)
class Segment:
    trial: int
    start: int
    length: int


def prepare_trial(rec, dt: float = DT) -> Trial:
    js, jc = rec.joint_states, rec.joint_commands
    t0 = float(js.time[0])
    ts = js.time - t0
    n = int(np.floor(ts[-1] / dt + 1e-6)) + 1
    k = np.clip(np.round(ts / dt).astype(np.int64), 0, n - 1)
    J = js.position.shape[1]
    q = np.full((n, J), np.nan)
    qd, tau = q.copy(), q.copy()
    q[k], qd[k], tau[k] = js.position, js.velocity, js.effort
    has = np.zeros(n, bool)
    has[k] = True
    tk = np.arange(n) * dt
    ci = np.searchsorted(jc.time - t0, tk + 1e-7, side="right") - 1
    ci = np.clip(ci, 0, len(jc.time) - 1)
    cmd = np.concatenate([jc.position[ci], jc.velocity[ci], jc.effort[ci], jc.kp[ci], jc.kd[ci]], axis=1)
    tr = Trial(name=str(rec.path), setup=rec.setup, t0=t0, cmd=cmd.astype(np.float32), q=q, qd=qd, tau=tau, has=has)
    if rec.setup == "floating_base":
        if rec.base_pose is None:
            raise ReplayError(f"{rec.path}: a floating_base recording needs /base_pose to start the replay "
                              "from the recorded base state")
        bp = rec.base_pose
        bt = bp.time - t0
        pos = np.stack([np.interp(tk, bt, bp.position[:, i]) for i in range(3)], axis=1)
        quat = np.stack([np.interp(tk, bt, _hemisphere(bp.orientation)[:, i]) for i in range(4)], axis=1)
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        # velocity: central differences over +-40 ms of the mocap track (noise / window)
        w = max(1, int(round(0.04 / dt)))
        vel = np.zeros_like(pos)
        vel[w:-w] = (pos[2 * w:] - pos[: -2 * w]) / (2 * w * dt)
        vel[:w], vel[-w:] = vel[w], vel[-w - 1]
        bk = np.clip(np.round(bt / dt).astype(np.int64), 0, n - 1)
        meas = np.full((n, 3), np.nan)
        meas[bk] = bp.position
        tr.base_pos, tr.base_quat, tr.base_vel, tr.base_meas = pos, quat, vel, meas
        gyro = np.full((n, 3), np.nan)
        if rec.imu is not None:
            ik = np.clip(np.round((rec.imu.time - t0) / dt).astype(np.int64), 0, n - 1)
            gyro[ik] = rec.imu.angular_velocity
        tr.gyro = gyro
    return tr


def smooth_valid(x: np.ndarray, has: np.ndarray, window_s: float = 0.03) -> np.ndarray:
    """Savitzky-Golay smoothing (quadratic, ~``window_s`` wide) of the sampled rows of ``x``
    (N, C); rows without a sample stay NaN."""
    from scipy.signal import savgol_filter

    idx = np.flatnonzero(has)
    out = np.full_like(x, np.nan)
    if len(idx) < 7:
        out[idx] = x[idx]
        return out
    rate_steps = max(1.0, float(np.median(np.diff(idx)))) if len(idx) > 1 else 1.0
    w = int(round(window_s / (DT * rate_steps))) | 1
    w = max(5, min(w, (len(idx) // 2) * 2 - 1))
    out[idx] = savgol_filter(x[idx], w, 2, axis=0, mode="interp")
    return out


def _hemisphere(q: np.ndarray) -> np.ndarray:
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def make_segments(trials: list[Trial], ranges: list[tuple[int, int, int]], length: int,
                  max_count: int | None = None) -> list[Segment]:
    """Non-overlapping segments of ``length`` steps inside ``ranges`` [(trial, begin, end)], evenly
    subsampled to at most ``max_count``; each starts on a joint-state sample."""
    segs = []
    for ti, b, e in ranges:
        has = trials[ti].has
        k = b
        while k + length <= e:
            s = k
            while s < k + length // 4 and not has[s]:
                s += 1
            if has[s] and s + length <= e:
                segs.append(Segment(ti, s, length))
            k += length
    if max_count is not None and len(segs) > max_count:
        pick = np.round(np.linspace(0, len(segs) - 1, max_count)).astype(int)
        segs = [segs[i] for i in pick]
    return segs


class Replayer:
    """Runs (ModelParams, Segment) pairs in chunks of ``chunk`` worlds of one Simulation."""

    def __init__(self, robot, setup: str, trials: list[Trial], base_pos=None, base_quat=None, device="cpu",
                 chunk: int = 64, seg_len: int = 300):
        self.robot, self.setup, self.trials = robot, setup, trials
        self.floating = setup == "floating_base"
        scene = SceneCfg(timestep=DT, fixed_base=not self.floating,
                         base_pos=tuple(base_pos) if base_pos is not None and not self.floating else None,
                         base_quat=tuple(base_quat) if base_quat is not None and not self.floating else (1, 0, 0, 0))
        self.mj_model = build_model(robot, scene)
        m = self.mj_model
        self.qadr, self.dadr = joint_indices(m, robot.joint_names)
        self.J = len(robot.joint_names)
        fields = WorldModelFields.fields(self.floating)
        if self.floating:
            nconmax, njmax = max(robot.nconmax, 16), max(robot.njmax, 64)
        else:
            nconmax, njmax = 8, 48
        self.chunk, self.seg_len = chunk, seg_len
        self.sim = Simulation(m, chunk, device, nconmax=nconmax, njmax=njmax, batched_fields=tuple(fields))
        self.device = self.sim.device
        limit = robot.per_joint(robot.torque_limit, "torque_limit")
        kp = robot.per_joint(robot.kp, "kp") if robot.kp else 0.0
        kd = robot.per_joint(robot.kd, "kd") if robot.kd else 0.0
        self.act = JointActuator(chunk, self.J, self.device, kp, kd, limit, max_delay_steps=MAX_DELAY)
        self.act.set_joint_delay(torch.zeros(chunk, self.J, dtype=torch.long))
        self.act.params["backlash_dt"].fill_(DT)
        self.t_qadr = torch.as_tensor(self.qadr, device=self.device)
        self.t_dadr = torch.as_tensor(self.dadr, device=self.device)
        self.qpos0 = torch.as_tensor(m.qpos0, dtype=torch.float32, device=self.device)
        self.world_fields = WorldModelFields(m, robot, self.t_dadr, self.floating)
        # the trials' arrays on the device
        t = lambda a: torch.as_tensor(np.nan_to_num(a, nan=0.0), dtype=torch.float32, device=self.device)
        self.d_cmd = [torch.as_tensor(tr.cmd, device=self.device) for tr in trials]
        # initial states from locally smoothed measurements: the sensor noise of a single sample
        # would otherwise persist through the segment as a state error
        # (positions over a wider window: on a stand the joints' dry friction holds an initial
        # position error for the whole segment, while the quadratic fit stays exact to third order)
        self.d_q0 = [t(smooth_valid(tr.q, tr.has, Q0_WINDOW_S)) for tr in trials]
        self.d_qd0 = [t(smooth_valid(tr.qd, tr.has)) for tr in trials]
        self.d_tau0 = [t(smooth_valid(tr.tau, tr.has)) for tr in trials]
        if self.floating:
            self.d_base = [t(np.concatenate([tr.base_pos, tr.base_quat, tr.base_vel, tr.gyro], 1)) for tr in trials]
        self._captured = False
        self.world_steps = 0

    # -- per-chunk setup ----------------------------------------------------------------------
    def _set_params(self, params: list[ModelParams]) -> None:
        self.world_fields.write(self.sim, params)
        write_actuator_params(self.act, params)
        self._offset = self.act.params["encoder_offset"]

    def _set_state(self, segs: list[Segment]) -> torch.Tensor:
        """Initial state and delay history of each world; returns the (W, L, 5J) commands."""
        L = self.seg_len
        cmds, q0, qd0, tau0, hist, base = [], [], [], [], [], []
        for s in segs:
            c = self.d_cmd[s.trial]
            cmds.append(c[s.start : s.start + L])
            lo = s.start - MAX_DELAY
            h = c[max(lo, 0) : s.start]
            if len(h) < MAX_DELAY:
                h = torch.cat([c[:1].expand(MAX_DELAY - len(h), -1), h], 0)
            hist.append(h)
            q0.append(self.d_q0[s.trial][s.start])
            qd0.append(self.d_qd0[s.trial][s.start])
            tau0.append(self.d_tau0[s.trial][s.start])
            if self.floating:
                base.append(self.d_base[s.trial][s.start])
        cmds, hist = torch.stack(cmds), torch.stack(hist)  # (W, L, 5J), (W, MAX_DELAY, 5J)
        q0, qd0 = torch.stack(q0), torch.stack(qd0)
        sim = self.sim
        qpos = self.qpos0.expand(self.chunk, -1).clone()
        qvel = torch.zeros_like(sim.qvel)
        # the encoder reads the motor side: with backlash the joint sits half the band behind it,
        # on the side the measured torque pushes
        tau0 = torch.stack(tau0)
        slack0 = 0.5 * self.act.params["backlash"] * torch.sign(tau0) * (tau0.abs() > 0.3)
        qpos[:, self.t_qadr] = q0 - self._offset - slack0
        self.act.params["backlash_slack"].copy_(slack0)
        qvel[:, self.t_dadr] = qd0
        if self.floating:
            b = torch.stack(base)
            qpos[:, 0:3], qpos[:, 3:7] = b[:, 0:3], b[:, 3:7]
            qvel[:, 0:3], qvel[:, 3:6] = b[:, 7:10], b[:, 10:13]
        sim.qpos.copy_(qpos)
        sim.qvel.copy_(qvel)
        sim.ctrl.zero_()
        sim.forward()
        # delay line: after the first push (head 1), lag d must read the command of step start - d
        buf = self.act.delay.buffer  # (MAX_DELAY + 1, W, 5J)
        self.act.delay.head.zero_()
        for d in range(1, MAX_DELAY + 1):
            buf[(1 - d) % buf.shape[0]] = hist[:, MAX_DELAY - d]
        return cmds

    # -- the replay ---------------------------------------------------------------------------
    def run(self, items: list[tuple[ModelParams, Segment]], keep_base: bool | None = None) -> dict[str, torch.Tensor]:
        """Replay every (params, segment) pair; returns traces (N, L, J) ``q`` (as the encoder reads
        it), ``qd``, ``tau`` (delivered) and, floating base, ``base_pos`` (N, L, 3) and ``gyro``."""
        if not self._captured:
            self.sim.capture_physics()
            self._captured = True
        L, J, W = self.seg_len, self.J, self.chunk
        N = len(items)
        out = {k: torch.empty(N, L, J, device=self.device) for k in ("q", "qd", "tau")}
        if self.floating:
            out["base_pos"] = torch.empty(N, L, 3, device=self.device)
            out["gyro"] = torch.empty(N, L, 3, device=self.device)
        sim, act = self.sim, self.act
        for c0 in range(0, N, W):
            chunk = items[c0 : c0 + W]
            n = len(chunk)
            chunk = chunk + [chunk[-1]] * (W - n)
            self._set_params([p for p, _ in chunk])
            cmds = self._set_state([s for _, s in chunk])
            buf = {k: torch.empty(W, L, J, device=self.device) for k in ("q", "qd", "tau")}
            if self.floating:
                bb, gb = torch.empty(W, L, 3, device=self.device), torch.empty(W, L, 3, device=self.device)
            # On CUDA the scope puts Warp's graph launches on torch's stream, so the torch actuator
            # work and the physics steps stay ordered without host synchronization.
            with sim._scope():
                for k in range(L):
                    act.command.copy_(cmds[:, k])
                    qd = sim.qvel[:, self.t_dadr]
                    tau = act.compute(sim.qpos[:, self.t_qadr], qd)
                    sim.ctrl.copy_(tau)
                    buf["q"][:, k] = act.q_measured
                    buf["qd"][:, k] = qd + act.params["backlash_slack_rate"]  # the motor-side encoder
                    buf["tau"][:, k] = act.tau  # the motor's torque: a discovered correction is not logged
                    if self.floating:
                        bb[:, k] = sim.qpos[:, 0:3]
                        gb[:, k] = sim.qvel[:, 3:6]
                    sim.physics_step()
            self.world_steps += W * L
            for key in ("q", "qd", "tau"):
                out[key][c0 : c0 + n] = buf[key][:n]
            if self.floating:
                out["base_pos"][c0 : c0 + n] = bb[:n]
                out["gyro"][c0 : c0 + n] = gb[:n]
            bad = ~torch.isfinite(buf["q"][:n]).all(dim=(1, 2))
            if bool(bad.any()):
                for key in out:
                    out[key][c0 : c0 + n][bad] = float("nan")
        return out
