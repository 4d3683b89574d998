"""Generate synthetic recordings of a Go1 with known hidden effects.

``simulate`` runs plain MuJoCo (``mj_step`` at 500 Hz) with this package's own motor driver:

every physics step i (t_i = i * 0.002 s from the recording's start) and for every joint j,

1. the driver acts on the latest command sent at ``t_k`` with ``t_k + latency_j <= t_i`` (it holds
   it until the next one acts; before the first one acts it holds the first command's values,
   which is also what it did during the unrecorded pre-roll);
2. it reads its encoder on the motor side: ``q_meas = q + s + encoder_offset`` and
   ``qd_meas = qd + sdot``, where ``s`` is the backlash slack (``effects.Backlash``; 0 without);
3. ``tau = kp_eff (q_cmd - q_meas) + kd_eff (qd_cmd - qd_meas) + tau_ff`` with
   ``kp_eff, kd_eff = kp_ratio kp, kd_ratio kd``, clipped to the motor limit (23.7 / 35.55 N·m),
   and 0 while a backlash gear is in free play;
4. the motor delivers ``strength × tau``, clipped by the torque-speed limit at ``qd_meas``;
5. that torque is the motor actuator's ctrl for the step, and is what ``effort`` records.

The recorded joint state at t_i is the encoder before the step (``q_meas``, ``qd_meas``) and the
torque of step 4, each plus Gaussian sensor noise; IMU (gyro, accelerometer, orientation from MuJoCo
sensors at the ``imu`` site) and base pose are recorded for ``floating_base``.  Every recorded time
is shifted by the case's constant ``time_offset_s``.  Sensor noise is a property of the log only:
the driver uses the noise-free encoder.

``generate`` writes one recording with ``legged_lab.io.recording.RecordingWriter``;
``generate_case`` writes a case's fit and holdout recordings and returns the truth.
"""

from __future__ import annotations

import json
import time as _time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .cases import Noise, SynthCase
from .effects import (
    backlash_step,
    driver_params,
    external_joint_torque,
    measured_position,
    motor_strength,
    pd_torque,
    scale_gains,
    torque_speed_clip,
)
from .excitation import Commands, build_commands
from .model import ROBOT_NAME, TIMESTEP, SynthRobot, build_robot, initial_state

PRE_ROLL_S = {"fixed_base": 0.5, "floating_base": 1.0}  # s of unrecorded settling before t = 0
STEP_NS = int(round(TIMESTEP * 1e9))
FALL_HEIGHT = 0.15  # m: a floating base below this has fallen
FALL_TILT = 1.0  # rad: a floating base tilted more than this has fallen


@dataclass
class SimResult:
    """Noise-free outcome of ``simulate``; N recorded samples, J joints, K commands.

    ``time`` (N,) s from 0 (physics time of each joint-state sample); ``position`` (N, J) rad is the
    encoder (motor side + offset), ``velocity`` (N, J) rad/s motor side, ``effort`` (N, J) N·m
    delivered; ``joint_position`` (N, J) rad is the true link angle (differs from ``position`` by
    the encoder offset and, with backlash, the slack).  For ``floating_base``: ``base_position``
    (N, 3) m and ``base_quat`` (N, 4) wxyz of the trunk, ``gyro`` (N, 3) rad/s and ``accel`` (N, 3)
    m/s² in the IMU frame, ``imu_quat`` (N, 4) wxyz; all None on the stand.
    """

    robot: SynthRobot
    commands: Commands
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    joint_position: np.ndarray
    base_position: np.ndarray | None
    base_quat: np.ndarray | None
    gyro: np.ndarray | None
    accel: np.ndarray | None
    imu_quat: np.ndarray | None
    fell: bool
    min_base_height: float | None
    max_tilt: float | None


def _rngs(seed: int):
    """Independent streams for the excitation and the noise, so one does not shift the other."""
    exc, noise = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(exc), np.random.default_rng(noise)


def _held_commands(cmds, dp, step_ns: np.ndarray, J: int):
    """The command each joint's driver acts on at every physics step (the latest one with
    ``t_sent + latency <= t``, in integer ns for exact comparisons): q, qd, tau_ff and the effective
    gains kp, kd, each (N, J)."""
    cmd_ns = np.round(cmds.time * 1e9).astype(np.int64)
    lat_ns = np.round(dp.latency * 1e9).astype(np.int64)
    active = np.empty((len(step_ns), J), dtype=np.int64)
    for j in range(J):
        active[:, j] = np.clip(np.searchsorted(cmd_ns + lat_ns[j], step_ns, side="right") - 1, 0, None)
    cols = np.arange(J)
    kp, kd = scale_gains(cmds.kp[active, cols], cmds.kd[active, cols], dp.kp_ratio, dp.kd_ratio)
    return cmds.position[active, cols], cmds.velocity[active, cols], cmds.effort[active, cols], kp, kd


def _fall_check(bpos: np.ndarray, bquat: np.ndarray) -> tuple[bool, float, float]:
    """(fell, min base height m, max tilt rad) of a floating-base run."""
    hmin = float(bpos[:, 2].min())
    # tilt = angle between the trunk's z axis and the world's: cos = 1 - 2 (x² + y²)
    up_z = 1.0 - 2.0 * (bquat[:, 1] ** 2 + bquat[:, 2] ** 2)
    tilt = float(np.arccos(np.clip(up_z, -1, 1)).max())
    return hmin < FALL_HEIGHT or tilt > FALL_TILT, hmin, tilt


def simulate(case: SynthCase, duration_s: float, seed: int | None = None) -> SimResult:
    """Run the case's robot, effects and excitation for ``duration_s`` s (noise-free).

    Joint states are sampled every physics step (500 Hz); ``generate`` decimates to the case's rates.
    """
    seed = case.seed if seed is None else seed
    exc_rng, _ = _rngs(seed)
    effects = case.effect_objects()
    robot = build_robot(case.setup, effects, case.base_pos, case.base_quat)
    m = robot.model
    dp = driver_params(effects, robot)
    cmds = build_commands(case.excitation, case.setup, duration_s, exc_rng)
    N = int(round(duration_s / TIMESTEP))
    J = len(robot.joint_names)

    step_ns = np.arange(N, dtype=np.int64) * STEP_NS
    q_cmd, qd_cmd, tau_ff, kp, kd = _held_commands(cmds, dp, step_ns, J)

    d = initial_state(robot, cmds.position[0])
    qa, da = robot.qpos_adr, robot.dof_adr
    lim = robot.torque_limit
    floating = case.setup == "floating_base"
    slack = np.zeros(J)  # backlash slack s = q_motor - q_joint, rad (stays 0 without backlash)

    def driver(i: int):
        """Delivered torque (J,) N·m at step i, and the encoder's (position, velocity) (J,)."""
        nonlocal slack
        q, qd = d.qpos[qa], d.qvel[da]
        q_meas = measured_position(q + slack, dp.encoder_offset)
        # PD torque if the motor moved with the joint (sdot = 0) decides engagement.
        tau0 = kp[i] * (q_cmd[i] - q_meas) + kd[i] * (qd_cmd[i] - qd) + tau_ff[i]
        engaged, sdot, slack_next = backlash_step(slack, tau0, kp[i], kd[i], dp.backlash, TIMESTEP)
        qd_meas = qd + sdot
        tau = pd_torque(q_cmd[i], qd_cmd[i], tau_ff[i], kp[i], kd[i], q_meas, qd_meas, lim)
        tau = np.where(engaged, tau, 0.0)  # free play: the (massless) motor transmits nothing
        tau = motor_strength(tau, dp.strength)
        tau = torque_speed_clip(tau, qd_meas, dp.stall_torque, dp.no_load_speed)
        slack = slack_next
        return tau, q_meas, qd_meas

    def external():
        """The concealed physics' joint torque at the current state and motor torque, into qfrc_applied."""
        d.qfrc_applied[da] = external_joint_torque(effects, d.qpos[qa], d.qvel[da], d.ctrl)

    # Unrecorded pre-roll holding the first command: the recording starts settled.
    for _ in range(int(round(PRE_ROLL_S[case.setup] / TIMESTEP))):
        d.ctrl[:] = driver(0)[0]
        external()
        mujoco.mj_step(m, d)

    pos = np.empty((N, J))
    vel = np.empty((N, J))
    eff = np.empty((N, J))
    jpos = np.empty((N, J))
    if floating:
        bpos, bquat = np.empty((N, 3)), np.empty((N, 4))
        gyro, acc, iquat = np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 4))
        g_adr, a_adr, q_adr = robot.gyro_adr, robot.accel_adr, robot.quat_adr
    for i in range(N):
        jpos[i] = d.qpos[qa]
        tau, pos[i], vel[i] = driver(i)
        d.ctrl[:] = tau
        external()
        eff[i] = tau
        if floating:
            bpos[i] = d.qpos[0:3]
            bquat[i] = d.qpos[3:7]
        mujoco.mj_step(m, d)
        if floating:
            # mj_step evaluates sensors in its forward pass, i.e. at the pre-step state t_i with
            # this step's ctrl: the accelerometer sees the acceleration this torque produces.
            sd = d.sensordata
            gyro[i] = sd[g_adr : g_adr + 3]
            acc[i] = sd[a_adr : a_adr + 3]
            iquat[i] = sd[q_adr : q_adr + 4]
        if not np.all(np.isfinite(d.qpos)):
            raise RuntimeError(f"case {case.name}: simulation diverged at t = {i * TIMESTEP:.3f} s")

    fell, hmin, tilt = _fall_check(bpos, bquat) if floating else (False, None, None)
    return SimResult(
        robot=robot,
        commands=cmds,
        time=step_ns / 1e9,
        position=pos,
        velocity=vel,
        effort=eff,
        joint_position=jpos,
        base_position=bpos if floating else None,
        base_quat=bquat if floating else None,
        gyro=gyro if floating else None,
        accel=acc if floating else None,
        imu_quat=iquat if floating else None,
        fell=fell,
        min_base_height=hmin,
        max_tilt=tilt,
    )


def _perturb_quat(q: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Rotate each wxyz quaternion (N, 4) by a random small rotation vector ~ N(0, sigma²) rad."""
    if sigma <= 0:
        return q.copy()
    v = rng.normal(0.0, sigma, size=(len(q), 3))
    ang = np.linalg.norm(v, axis=1, keepdims=True)
    axis = np.divide(v, ang, out=np.zeros_like(v), where=ang > 0)
    dq = np.concatenate([np.cos(ang / 2), axis * np.sin(ang / 2)], axis=1)
    w1, x1, y1, z1 = q.T
    w2, x2, y2, z2 = dq.T
    out = np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=1,
    )
    out /= np.linalg.norm(out, axis=1, keepdims=True)  # same sign convention as the input
    return out


def _decimation(rate_hz: float) -> int:
    n = int(round(1.0 / (rate_hz * TIMESTEP)))
    if n < 1 or abs(n * rate_hz * TIMESTEP - 1.0) > 1e-9:
        raise ValueError(f"rate {rate_hz} Hz must divide the 500 Hz physics rate")
    return n


def _write_recording(path: Path, case: SynthCase, sim, encoding: str, t_rec, pos, vel, eff, t_cmd, base) -> None:
    """Write the noisy log to ``path``, topics interleaved in time order; ``base`` holds the floating
    base's streams (IMU orientation, gyro, accelerometer, then /base_pose times, positions and
    orientations) or is None for a fixed base."""
    from legged_lab.io.recording import RecordingWriter  # the project's one MCAP writer

    path.parent.mkdir(parents=True, exist_ok=True)
    kwargs = {}
    if case.setup == "fixed_base":
        kwargs = {"base_pos": tuple(sim.robot.base_pos), "base_quat": tuple(sim.robot.base_quat)}
    if base is not None:
        iq, gyro, acc, t_base, bpos, bq = base
        nb = len(t_base)
    floating = base is not None
    n = len(t_rec)
    cmds = sim.commands
    # The description must not give the hidden effects away.
    with RecordingWriter(
        path,
        ROBOT_NAME,
        case.setup,
        list(sim.robot.joint_names),
        encoding=encoding,
        description="synthetic recording (tools.calibrate.synth)",
        **kwargs,
    ) as w:
        # Interleave topics in time order, as a live logger would.
        k = 0
        b = 0
        K = len(t_cmd)
        for i in range(n):
            while k < K and t_cmd[k] <= t_rec[i]:
                w.joint_commands(
                    float(t_cmd[k]),
                    cmds.position[k],
                    cmds.velocity[k],
                    cmds.effort[k],
                    cmds.kp[k],
                    cmds.kd[k],
                )
                k += 1
            w.joint_states(float(t_rec[i]), pos[i], vel[i], eff[i])
            if floating:
                w.imu(float(t_rec[i]), iq[i], gyro[i], acc[i])
                while b < nb and t_base[b] <= t_rec[i]:
                    w.base_pose(float(t_base[b]), bpos[b], bq[b])
                    b += 1
        while k < K:
            w.joint_commands(
                float(t_cmd[k]), cmds.position[k], cmds.velocity[k], cmds.effort[k], cmds.kp[k], cmds.kd[k]
            )
            k += 1


def generate(
    case: SynthCase,
    path: str | Path,
    duration_s: float = 60.0,
    seed: int | None = None,
    encoding: str = "json",
) -> dict:
    """Simulate ``case`` for ``duration_s`` s with ``seed`` (default ``case.seed``) and write ``path``.

    Returns metadata: the truth (``effects``), the settings, counts, timings and fall check.
    Raises RuntimeError if a floating-base robot fell (the benchmark must not contain falls).
    """
    seed = case.seed if seed is None else int(seed)
    t_start = _time.perf_counter()
    sim = simulate(case, duration_s, seed)
    t_sim = _time.perf_counter() - t_start
    if sim.fell:
        raise RuntimeError(
            f"case {case.name}: the robot fell (min base height {sim.min_base_height:.3f} m, "
            f"max tilt {sim.max_tilt:.2f} rad)"
        )
    _, noise_rng = _rngs(seed)
    nz: Noise = case.noise
    every = _decimation(case.state_rate_hz)
    idx = np.arange(0, len(sim.time), every)
    n, J = len(idx), sim.position.shape[1]
    t_rec = sim.time[idx] + case.time_offset_s
    pos = sim.position[idx] + noise_rng.normal(0, nz.position, (n, J))
    vel = sim.velocity[idx] + noise_rng.normal(0, nz.velocity, (n, J))
    eff = sim.effort[idx] + noise_rng.normal(0, nz.effort, (n, J))
    floating = case.setup == "floating_base"
    if floating:
        gyro = sim.gyro[idx] + noise_rng.normal(0, nz.gyro, (n, 3))
        acc = sim.accel[idx] + noise_rng.normal(0, nz.accel, (n, 3))
        iq = _perturb_quat(sim.imu_quat[idx], nz.orientation, noise_rng)
        bidx = np.arange(0, len(sim.time), _decimation(case.base_pose_rate_hz))
        nb = len(bidx)
        t_base = sim.time[bidx] + case.time_offset_s
        bpos = sim.base_position[bidx] + noise_rng.normal(0, nz.base_position, (nb, 3))
        bq = _perturb_quat(sim.base_quat[bidx], nz.base_orientation, noise_rng)
    cmds = sim.commands
    t_cmd = cmds.time + case.time_offset_s

    path = Path(path)
    base = (iq, gyro, acc, t_base, bpos, bq) if floating else None
    _write_recording(path, case, sim, encoding, t_rec, pos, vel, eff, t_cmd, base)
    t_total = _time.perf_counter() - t_start
    return {
        "path": str(path),
        "case": case.name,
        "robot": ROBOT_NAME,
        "setup": case.setup,
        "seed": seed,
        "duration_s": float(duration_s),
        "encoding": encoding,
        "effects": [e.to_dict() for e in case.effect_objects()],
        "time_offset_s": case.time_offset_s,
        "joint_names": list(sim.robot.joint_names),
        "n_joint_states": int(n),
        "n_joint_commands": int(len(t_cmd)),
        "command_rate_hz": case.excitation.command_rate_hz,
        "state_rate_hz": case.state_rate_hz,
        "noise": case.noise.to_dict(),
        "excitation": case.excitation.to_dict(),
        "segments": [[float(t), kind] for t, kind in cmds.segment_starts],
        "base_pos": list(map(float, sim.robot.base_pos)) if case.setup == "fixed_base" else None,
        "base_quat": list(map(float, sim.robot.base_quat)) if case.setup == "fixed_base" else None,
        "min_base_height": sim.min_base_height,
        "max_tilt": sim.max_tilt,
        "simulate_s": t_sim,
        "total_s": t_total,
    }


OUTPUT_NAMES = ("fit.mcap", "holdout.mcap", "truth.json")
"""What ``generate_case`` writes into its folder."""


def generate_case(
    case: SynthCase, out_dir: str | Path, duration_s: float = 60.0, encoding: str = "json"
) -> dict:
    """Write ``out_dir/fit.mcap`` and ``out_dir/holdout.mcap`` (the holdout variant: its own seed,
    excitation and time offset, see ``SynthCase.holdout``) and ``out_dir/truth.json``.

    File names do not name the effect.  Returns ``{"fit": [path], "holdout": [path], "truth": [effects]}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fit_name, holdout_name, truth_name = OUTPUT_NAMES
    fit = generate(case, out / fit_name, duration_s, case.seed, encoding)
    hold_case = case.holdout()
    hold = generate(hold_case, out / holdout_name, duration_s, hold_case.seed, encoding)
    result = {"fit": [fit["path"]], "holdout": [hold["path"]], "truth": fit["effects"]}
    (out / truth_name).write_text(
        json.dumps({"case": case.name, **result, "fit_meta": fit, "holdout_meta": hold}, indent=2)
    )
    return result
