"""Evaluate MIMOC policies and the MPC they imitated in plain C MuJoCo, on the same commands and pushes.

Two simulator settings:

* ``train``: the training model as is (Euler, 2 ms physics, ideal PD at the physics rate), the
  setting the policies trained in (MuJoCo Warp there, MuJoCo C here).
* ``sim2sim``: a setting no policy trained in: the ``implicitfast`` integrator, 1 ms physics,
  and a different actuator model: a DC-motor torque-speed line (``stall * (1 - |qd| / no_load)``,
  no-load speed ``NO_LOAD_SCALE`` x the robot's velocity limit), the command reaching the motors
  ``DELAY_S`` late, and motors at ``MOTOR_STRENGTH`` of their nominal torque.

Controllers: an exported ONNX policy (``--policy``; observation layout, gains and action scale from
its metadata, the gait clock advanced at the metadata's period), a training snapshot
(``--snapshot FILE:ITER``), or the convex-MPC reference controller (``--mpc``), whose torque goes
through the same actuator model.

Episode: the command schedule of ``tools.reference.commands`` over the dataset's range (stand,
each axis to its maximum and minimum, then seeded random combinations; hold 2 s, ramp 1 s),
optional pushes (planar base-velocity kicks of ``--push`` m/s in seeded random directions every
``--push-every`` s). A fall (base below half its height, |roll| or |pitch| > 1 rad, or a non-foot
body on the ground) is counted and the robot restarts standing.

Metrics (JSON): ``vel_rms_error_mps`` (planar velocity against the command, RMS over control steps
at least 0.5 s after a start and 1 s after a push), ``yaw_rate_rms_error_radps``, ``falls``,
``falls_per_min``, ``torque_rms_Nm``, ``torque_rate_rms_Nm_per_s`` (RMS of the applied torque's
change per physics step / dt: the smoothness), ``grf_*`` (vertical ground reaction force per foot,
binned over the gait phase of the stance legs: mean profile and peak).

    python experiments/mimoc/sim2sim.py --robot go1 --policy P.onnx --setting sim2sim --duration 30 \
        --push 0.5 --out result.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from legged_lab.actuators import DelayBuffer, clip_torque, pd_torque, torque_speed_limit  # noqa: E402

NO_LOAD_SCALE = 1.25
"""No-load speed of the sim2sim motors relative to the robot's velocity limit."""
DELAY_S = 0.005
"""Latency of the commanded targets/torques in the sim2sim setting, s."""
MOTOR_STRENGTH = 0.9
"""Share of the nominal torque the sim2sim motors give."""
SETTLE_S = 0.5
PUSH_SETTLE_S = 1.0
PHASE_BINS = 20


@dataclass
class Setting:
    name: str
    timestep: float
    integrator: int
    dc_motor: bool
    delay_s: float
    strength: float


SETTINGS = {
    "train": Setting("train", 0.002, int(mujoco.mjtIntegrator.mjINT_EULER), False, 0.0, 1.0),
    "sim2sim": Setting("sim2sim", 0.001, int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST), True, DELAY_S, MOTOR_STRENGTH),
}


def quat_rpy(q):
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


class Actuator:
    """Per-physics-step torque of the setting's actuator model from a PD target or a torque command.

    The laws are ``legged_lab.actuators``' own (``pd_torque``, ``torque_speed_limit``,
    ``clip_torque``, ``DelayBuffer``), here on numpy arrays and a float64 CPU delay line of one
    world, so the numbers are the ones the plain numpy expressions give. Order per step: the command
    is delayed, the PD law (or the torque command) is scaled by the motor strength, then clipped to
    the strength-scaled torque limit (``sim2sim``: its torque-speed line). The motors act on the
    command pushed ``delay_steps + 1`` physics steps before, one step more than ``DELAY_S``: the
    first physics step after a new command still runs the previous one.

    Cost of the shared torch delay line against a Python list as the queue, measured on the shared
    2-core CPU (load about 10): importing torch adds a fixed 13 s per run (a 1 s episode 25.9 s
    against 12.5 s, a 10 s episode 33.9 s against 20.3 s; ``import torch`` alone 8.7 s), and
    ``torque`` takes 170 us per physics step against 57 us, within the noise of a whole run.
    """

    def __init__(self, setting: Setting, kp, kd, torque_limit, velocity_limit):
        self.s = setting
        self.kp, self.kd = np.asarray(kp), np.asarray(kd)
        self.limit = np.asarray(torque_limit) * setting.strength
        self.no_load = np.asarray(velocity_limit) * NO_LOAD_SCALE
        self.delay_steps = int(round(setting.delay_s / setting.timestep))
        self.delay = DelayBuffer(1, len(self.limit), self.delay_steps + 1, "cpu", torch.float64)
        self.delay.set_delay(self.delay_steps + 1)
        self.kind = "pd"

    @staticmethod
    def _row(value) -> torch.Tensor:
        return torch.from_numpy(np.array(value, dtype=float).reshape(1, -1))

    def reset(self, cmd):
        """Fill the delay line with ``cmd`` = ("pd", q_target) or ("tau", tau)."""
        self.kind = cmd[0]
        self.delay.reset(torch.ones(1, dtype=torch.bool), self._row(cmd[1]))

    def torque(self, cmd, q, qd):
        """``cmd`` = ("pd", q_target) or ("tau", tau), of the kind ``reset`` had; the delayed
        command drives the motor."""
        kind, value = cmd
        if kind != self.kind:
            raise ValueError(f"command of kind {kind!r}; the delay line holds {self.kind!r} commands")
        self.delay.push(self._row(value))
        value = self.delay.read()[0].numpy()
        tau = pd_torque(value, q, qd, self.kp, self.kd) if kind == "pd" else value
        tau = tau * self.s.strength
        limit = self.limit
        if self.s.dc_motor:
            limit = torque_speed_limit(qd, limit, self.no_load)
        return clip_torque(tau, limit)


class PolicyController:
    """An exported policy: observations from the metadata layout, joint-position residual actions."""

    def __init__(self, fn, metadata: dict, control_dt: float):
        self.fn, self.md = fn, metadata
        self.default = np.asarray(metadata["default_joint_pos"], dtype=float)
        self.scale = np.asarray(metadata["action_scale"], dtype=float)
        self.layout = metadata["observation"]
        period = [t.get("params", {}).get("period_s") for t in self.layout if t["name"] == "gait_clock"]
        self.period = float(period[0]) if period and period[0] else 0.0
        self.dt = control_dt
        self.kp, self.kd = metadata["kp"], metadata["kd"]
        self.kind = "pd"

    def reset(self, data):
        self.phase = 0.0

    def obs(self, data, jq, jv, cmd):
        q = data.qpos
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, q[3:7])
        rot = rot.reshape(3, 3)
        parts = []
        for term in self.layout:
            n = term["name"]
            if n == "joint_pos_rel":
                v = q[jq] - self.default
            elif n == "joint_pos":
                v = q[jq]
            elif n == "joint_vel":
                v = data.qvel[jv]
            elif n == "base_height":
                v = q[2:3]
            elif n == "base_lin_vel":
                v = rot.T @ data.qvel[0:3]
            elif n == "base_ang_vel":
                v = data.qvel[3:6]
            elif n == "projected_gravity":
                v = rot.T @ np.array([0.0, 0.0, -1.0])
            elif n == "velocity_command":
                v = cmd
            elif n == "gait_clock":
                v = np.array([math.cos(2 * math.pi * self.phase), math.sin(2 * math.pi * self.phase)])
            elif n == "last_action":
                v = self.last
            else:
                raise ValueError(f"policy observation term {n!r} is not known to sim2sim.py")
            v = np.asarray(v, dtype=float) * term["scale"]
            if "clip" in term:
                v = np.clip(v, -term["clip"], term["clip"])
            parts.append(v)
        return np.concatenate(parts).astype(np.float32)

    def control(self, data, jq, jv, t_episode, cmd):
        if t_episode == 0.0:
            self.last = np.zeros(len(self.default))
        a = np.asarray(self.fn(self.obs(data, jq, jv, cmd)), dtype=float).reshape(-1)
        self.last = a
        if self.period > 0:
            self.phase = (self.phase + self.dt / self.period) % 1.0
        return ("pd", self.default + self.scale * a)


class MPCController:
    """The convex-MPC reference controller of tools.reference, its torques through the actuator model."""

    kind = "tau"

    def __init__(self, model, robot, gait_name: str, control_dt: float):
        from tools.reference.controller import ControllerCfg, ReferenceController
        from tools.reference.gait import get_gait

        self.gait = get_gait(gait_name)
        self.ctrl = ReferenceController(model, robot, self.gait, ControllerCfg(), control_dt=control_dt)
        self.kp = self.kd = np.zeros(12)

    def reset(self, data):
        self.ctrl.reset(data)

    def control(self, data, jq, jv, t_episode, cmd):
        s = self.ctrl.kin.read(data)
        tau, _ = self.ctrl.compute(s, t_episode, cmd)
        return ("tau", tau)

    @property
    def phase_fn(self):
        return self.gait.phase


def foot_forces(model, data, foot_geoms, ground):
    """(4,) world vertical contact force on each foot geom, N."""
    f = np.zeros(len(foot_geoms))
    c6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        pair = (c.geom1, c.geom2)
        if ground not in pair:
            continue
        other = c.geom2 if c.geom1 == ground else c.geom1
        if other not in foot_geoms:
            continue
        mujoco.mj_contactForce(model, data, i, c6)
        frame = np.asarray(c.frame).reshape(3, 3)
        world = frame.T @ c6[:3]
        # Force on geom2 from geom1 along the normal (geom1 -> geom2); flip to "ground on foot".
        sign = 1.0 if c.geom2 == other else -1.0
        f[foot_geoms.index(other)] += sign * world[2]
    return f


def evaluate(robot_name: str, controller_factory, setting: Setting, duration: float, push: float, push_every: float,
             seed: int, ranges=None, gait_period: float = 0.36, control_dt: float = 0.01) -> dict:
    from legged_lab.robots import get_robot
    from legged_lab.sim.scene import SceneCfg, build_model, default_qpos, joint_indices
    from tools.reference.commands import ROBOT_RANGES, CommandSchedule

    robot = get_robot(robot_name)
    model = build_model(robot, SceneCfg(timestep=setting.timestep))
    model.opt.integrator = setting.integrator
    data = mujoco.MjData(model)
    decimation = int(round(control_dt / setting.timestep))
    jq, jv = joint_indices(model, robot.joint_names)
    ctrl = controller_factory(model, robot, control_dt)
    act = Actuator(setting, ctrl.kp, ctrl.kd, robot.per_joint(robot.torque_limit, "torque_limit"),
                   robot.per_joint(robot.velocity_limit, "velocity_limit"))
    schedule = CommandSchedule(ranges or ROBOT_RANGES[robot_name], duration, seed=seed)
    rng = np.random.default_rng(seed + 1000)
    base_id = model.body(robot.base_body).id
    allowed = {model.body(b).id for b in robot.allowed_contact_bodies} | {0}
    foot_geoms = [[g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body(b).id
                   and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE][0] for b in robot.foot_bodies]
    ground = model.geom("ground").id
    h0 = robot.init_base_height

    def reset():
        mujoco.mj_resetData(model, data)
        data.qpos[:] = default_qpos(model, robot)
        mujoco.mj_forward(model, data)
        ctrl.reset(data)
        act.reset(("pd", data.qpos[jq].copy()) if ctrl.kind == "pd" else ("tau", np.zeros(12)))

    reset()
    n = int(round(duration / control_dt))
    err_v, err_w, taus, rates, grf, phases = [], [], [], [], [], []
    falls, t_episode, since_push, last_tau = 0, 0.0, 1e9, None
    next_push = push_every
    for k in range(n):
        t = k * control_dt
        cmd = schedule(t)
        if push > 0 and t >= next_push:
            ang = rng.uniform(0, 2 * math.pi)
            data.qvel[0:2] += push * np.array([math.cos(ang), math.sin(ang)])
            next_push += push_every
            since_push = 0.0
        command = ctrl.control(data, jq, jv, t_episode, cmd)
        for _ in range(decimation):
            tau = act.torque(command, data.qpos[jq], data.qvel[jv])
            if last_tau is not None:
                rates.append((tau - last_tau) / setting.timestep)
            last_tau = tau
            data.ctrl[:] = tau
            mujoco.mj_step(model, data)
        taus.append(tau)
        t_episode += control_dt
        since_push += control_dt
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, data.qpos[3:7])
        v_b = rot.reshape(3, 3).T @ data.qvel[0:3]
        if t_episode >= SETTLE_S and since_push >= PUSH_SETTLE_S:
            err_v.append(v_b[:2] - cmd[:2])
            err_w.append(data.qvel[5] - cmd[2])
        fz = foot_forces(model, data, foot_geoms, ground)
        grf.append(fz)
        phases.append((t_episode / gait_period) % 1.0)
        if fallen(model, data, base_id, 0.5 * h0, ground, allowed):
            falls += 1
            reset()
            t_episode, last_tau = 0.0, None
    res = {"robot": robot_name, "setting": setting.name, "duration_s": duration, "push_mps": push,
           "push_every_s": push_every, "seed": seed}
    return {**res, **metrics(err_v, err_w, taus, rates, grf, phases, falls, duration, gait_period),
            "total_weight_N": float(sum(model.body_mass) * 9.81)}


def fallen(model, data, base_id: int, min_height: float, ground: int, allowed: set[int]) -> bool:
    """Base below ``min_height`` (m), |roll| or |pitch| over 1 rad, or a body not in ``allowed`` on the ground."""
    roll, pitch, _ = quat_rpy(data.qpos[3:7])
    bad_contact = any(
        (data.contact[i].geom1 == ground and model.geom_bodyid[data.contact[i].geom2] not in allowed)
        or (data.contact[i].geom2 == ground and model.geom_bodyid[data.contact[i].geom1] not in allowed)
        for i in range(data.ncon))
    return data.xpos[base_id][2] < min_height or abs(roll) > 1.0 or abs(pitch) > 1.0 or bad_contact


def metrics(err_v, err_w, taus, rates, grf, phases, falls: int, duration: float, gait_period: float) -> dict:
    """The module docstring's metrics from the per-step lists of ``evaluate``."""
    ev = np.array(err_v) if err_v else np.zeros((1, 2))
    tau = np.array(taus)
    rate = np.array(rates) if rates else np.zeros((1, 12))
    grf = np.array(grf)
    ph = np.array(phases)
    bins = np.minimum((ph * PHASE_BINS).astype(int), PHASE_BINS - 1)
    profile = np.array([[grf[bins == b, i].mean() if np.any(bins == b) else 0.0 for b in range(PHASE_BINS)]
                        for i in range(grf.shape[1])])
    return {
        "vel_rms_error_mps": float(np.sqrt(np.mean(np.sum(ev**2, axis=1)))),
        "vx_rms_error_mps": float(np.sqrt(np.mean(ev[:, 0] ** 2))), "vy_rms_error_mps": float(np.sqrt(np.mean(ev[:, 1] ** 2))),
        "yaw_rate_rms_error_radps": float(np.sqrt(np.mean(np.square(err_w)))) if err_w else float("nan"),
        "falls": falls, "falls_per_min": falls / (duration / 60.0),
        "torque_rms_Nm": float(np.sqrt(np.mean(tau**2))),
        "torque_rate_rms_Nm_per_s": float(np.sqrt(np.mean(rate**2))),
        "grf_z_mean_N": grf.mean(axis=0).round(2).tolist(), "grf_z_peak_N": grf.max(axis=0).round(1).tolist(),
        "grf_z_profile_N": profile.round(2).tolist(), "grf_phase_bins": PHASE_BINS, "gait_period_s": gait_period,
    }


def policy_factory(path: str):
    from legged_lab.io.policy_export import OnnxPolicy

    pol = OnnxPolicy(path)

    def make(model, robot, control_dt):
        if float(pol.metadata["control_dt"]) != control_dt:
            raise ValueError(f"{path}: control_dt {pol.metadata['control_dt']} s, sim2sim runs {control_dt} s")
        return PolicyController(pol, pol.metadata, control_dt)

    return make, pol.metadata


def snapshot_factory(task: str, state: dict):
    """A training snapshot's actor as a numpy policy (through the task's ONNX metadata)."""
    import torch

    from legged_lab import registry
    from legged_lab.runner import RunCfg, Runner, make_env, policy_metadata

    spec = registry.get(task)
    cfg = RunCfg(task=task, device="cpu", env=spec.env_cfg(), agent=spec.agent_cfg())
    cfg.env.num_envs = 1
    env = make_env(cfg)
    runner = Runner(env, cfg.agent, None, "cpu", task)
    metadata = policy_metadata(env, task)
    actor = runner.alg.get_policy()

    def load(sd):
        actor.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in sd.items()}, strict=False)
        module = actor.as_onnx(verbose=False).to("cpu").eval()

        def fn(obs):
            with torch.inference_mode():
                return module(torch.as_tensor(obs, dtype=torch.float32)[None]).numpy()[0]

        return fn

    def make_for(sd):
        fn = load(sd)
        return lambda model, robot, control_dt: PolicyController(fn, metadata, control_dt)

    return make_for, metadata


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", required=True)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--policy", help="exported ONNX policy")
    g.add_argument("--mpc", action="store_true", help="the convex-MPC reference controller")
    ap.add_argument("--gait", default="trot")
    ap.add_argument("--setting", choices=sorted(SETTINGS), default="sim2sim")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--push", type=float, default=0.0, help="push size, m/s")
    ap.add_argument("--push-every", type=float, default=3.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    from tools.reference.gait import get_gait

    period = get_gait(a.gait).period
    control_dt = 0.01  # the MPC's, and the MIMOC policies'; another policy runs at its own
    if a.mpc:
        factory = lambda model, robot, dt: MPCController(model, robot, a.gait, dt)
    else:
        factory, metadata = policy_factory(a.policy)
        control_dt = float(metadata["control_dt"])
    res = evaluate(a.robot, factory, SETTINGS[a.setting], a.duration, a.push, a.push_every, a.seed, gait_period=period,
                   control_dt=control_dt)
    res["controller"] = "mpc" if a.mpc else a.policy
    text = json.dumps(res, indent=2)
    if a.out:
        Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
