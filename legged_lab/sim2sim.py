"""python -m legged_lab.sim2sim POLICY.onnx [robot=NAME] [duration_s=30] [pushes=0] [push_mps=0.5]
       [seed=0] [out=result.json] [overwrite=0]

Run an exported policy (docs/formats/policy.md) in plain MuJoCo, not MuJoCo Warp: 1 kHz physics
with the implicitfast integrator, the policy's own PD law and torque limit at every physics step,
and the observations built from the MuJoCo state by the metadata's layout. Only the ONNX file and
the robot's model from the robot registry are read, so a policy that passes here does not lean on
anything of the training env. Prints a JSON report (and writes it to out=): planar linear-velocity
and yaw-rate tracking RMS errors, falls, falls per minute, torque RMS and the commands used.
Tracking counts the control steps at least 0.5 s after a (re)start, 1 s after a push and 1 s after a
command change. A fall (base below half its start height, roll or pitch above 1 rad, or a body other
than the robot's feet and allowed contact bodies on the ground) restarts the robot standing.

robot      robot name; default the metadata's robot
duration_s simulated time, s
pushes     number of base pushes, evenly spread over the run
push_mps   planar base-velocity change of each push, m/s (seeded direction)
seed       seed of the command schedule and the push directions
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from legged_lab.actuators.dc_motor import clip_torque, torque_speed_limit
from legged_lab.actuators.pd import pd_torque
from legged_lab.utils.cli_args import key_values, number, refuse_to_replace

PHYSICS_DT_S = 0.001
SETTLE_AFTER_RESET_S = 0.5
"""Time after a start or restart that tracking does not count, s."""
SETTLE_AFTER_PUSH_S = 1.0
"""Time after a push that tracking does not count, s."""
SETTLE_AFTER_COMMAND_S = 1.0
"""Time after a command change that tracking does not count, s: the settling time of training's own
evaluation (``legged_lab.runner.evaluation.EVAL_SETTLE_S``), so the two errors compare."""
COMMAND_HOLD_S = (2.0, 3.0)
"""Each command of the schedule is held for a uniform time in this range, s."""
MAX_TILT_RAD = 1.0
"""A roll or pitch above this is a fall."""
KEYS = {"robot", "duration_s", "pushes", "push_mps", "seed", "out", "overwrite"}
OBSERVATION_TERMS = ("base_lin_vel", "base_ang_vel", "projected_gravity", "base_height", "velocity_command",
                     "joint_pos_rel", "joint_pos", "joint_vel", "last_action", "gait_phase")


@dataclass
class RobotState:
    """What the observation terms read: the base frame and the joints of one MuJoCo state."""

    base_pos_w: np.ndarray
    """(3,) m."""
    rot_wb: np.ndarray
    """(3, 3) base-to-world rotation."""
    base_lin_vel_w: np.ndarray
    """(3,) m/s, world frame."""
    base_ang_vel_b: np.ndarray
    """(3,) rad/s, base frame (MuJoCo's free joint keeps it so)."""
    joint_pos: np.ndarray
    """(n,) rad."""
    joint_vel: np.ndarray
    """(n,) rad/s."""

    @property
    def base_lin_vel_b(self) -> np.ndarray:
        return self.rot_wb.T @ self.base_lin_vel_w

    @property
    def projected_gravity_b(self) -> np.ndarray:
        return self.rot_wb.T @ np.array([0.0, 0.0, -1.0])


def read_state(data: mujoco.MjData, base_qpos: int, base_qvel: int, jq: np.ndarray, jv: np.ndarray) -> RobotState:
    """The state of ``data``; ``base_qpos``/``base_qvel`` are the free joint's addresses, ``jq``/``jv``
    the joints' (n,) addresses in policy order."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, data.qpos[base_qpos + 3 : base_qpos + 7])
    return RobotState(data.qpos[base_qpos : base_qpos + 3].copy(), rot.reshape(3, 3),
                      data.qvel[base_qvel : base_qvel + 3].copy(), data.qvel[base_qvel + 3 : base_qvel + 6].copy(),
                      data.qpos[jq].copy(), data.qvel[jv].copy())


class ObservationBuilder:
    """The policy observation of the metadata's ``observation`` layout, from a ``RobotState``: each
    term is ``clip(scale * value)`` with the definitions of ``legged_lab.mdp.observations``."""

    def __init__(self, metadata: dict, source: str):
        self.terms = metadata["observation"]
        self.default = np.asarray(metadata["default_joint_pos"], dtype=float)
        for term in self.terms:
            if term.get("name") not in OBSERVATION_TERMS:
                raise ValueError(f"{source}: observation term {term.get('name')!r} is not one sim2sim can build; "
                                 f"expected one of {list(OBSERVATION_TERMS)}")

    def __call__(self, s: RobotState, command: np.ndarray, last_action: np.ndarray, t_episode_s: float) -> np.ndarray:
        """(obs_dim,) float32; ``command`` (3,) vx, vy (m/s), yaw rate (rad/s) in the base frame,
        ``last_action`` (n,) the previous policy output, ``t_episode_s`` the time since the (re)start."""
        parts = []
        for term in self.terms:
            value = self._value(term, s, command, last_action, t_episode_s)
            value = np.asarray(value, dtype=float) * np.asarray(term["scale"], dtype=float)
            if term.get("clip") is not None:
                value = np.clip(value, -term["clip"], term["clip"])
            parts.append(value)
        return np.concatenate(parts).astype(np.float32)

    def _value(self, term: dict, s: RobotState, command, last_action, t: float) -> np.ndarray:
        name = term["name"]
        if name == "gait_phase":
            angle = 2.0 * math.pi * t / float(term.get("params", {}).get("period_s", 0.5))
            return np.array([math.cos(angle), math.sin(angle)])
        return {"base_lin_vel": lambda: s.base_lin_vel_b, "base_ang_vel": lambda: s.base_ang_vel_b,
                "projected_gravity": lambda: s.projected_gravity_b, "base_height": lambda: s.base_pos_w[2:3],
                "velocity_command": lambda: command, "joint_pos_rel": lambda: s.joint_pos - self.default,
                "joint_pos": lambda: s.joint_pos, "joint_vel": lambda: s.joint_vel,
                "last_action": lambda: last_action}[name]()


class TorqueLaw:
    """The metadata's PD law and torque limit: ``actuator`` (the torque-speed line) where present,
    else the constant ``torque_limit``. Arrays (n,)."""

    def __init__(self, metadata: dict):
        self.kp = np.asarray(metadata["kp"], dtype=float)
        self.kd = np.asarray(metadata["kd"], dtype=float)
        actuator = metadata.get("actuator")
        if actuator:
            self.limit = np.asarray(actuator["torque_limit_Nm"], dtype=float)
            self.stall = np.asarray(actuator["stall_torque_Nm"], dtype=float)
            self.no_load = np.array([math.inf if v is None else v for v in actuator["no_load_speed_rad_per_s"]])
        else:
            self.limit = np.asarray(metadata["torque_limit"], dtype=float)
            self.stall, self.no_load = None, None

    def __call__(self, q_target: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """(n,) joint torque, N·m."""
        limit = self.limit
        if self.stall is not None:
            limit = np.minimum(limit, torque_speed_limit(qd, self.stall, self.no_load))
        return clip_torque(pd_torque(q_target, q, qd, self.kp, self.kd), limit)


def command_schedule(metadata: dict, duration_s: float, rng: np.random.Generator) -> list[dict]:
    """Velocity commands drawn uniformly in the metadata's ranges, each held for ``COMMAND_HOLD_S``:
    a list of ``{"start_s", "command": [vx, vy, wz]}`` covering ``duration_s``."""
    ranges = next((c["range"] for c in metadata.get("commands") or [] if c.get("name") == "velocity_command"), None)
    if ranges is None:
        ranges = [[0.0, 0.0]] * 3
    lo, hi = np.asarray(ranges, dtype=float).T
    schedule, t = [], 0.0
    while t < duration_s:
        schedule.append({"start_s": round(t, 6), "command": [float(v) for v in rng.uniform(lo, hi)]})
        t += float(rng.uniform(*COMMAND_HOLD_S))
    return schedule


def _fallen(model, data, state: RobotState, init_height: float, allowed_bodies: set[int], ground: int) -> bool:
    """Base below half its initial height, roll or pitch above ``MAX_TILT_RAD``, or a body outside
    ``allowed_bodies`` touching the ground geom."""
    g = state.projected_gravity_b
    roll, pitch = math.atan2(-g[1], -g[2]), math.asin(float(np.clip(g[0], -1.0, 1.0)))
    if state.base_pos_w[2] < 0.5 * init_height or abs(roll) > MAX_TILT_RAD or abs(pitch) > MAX_TILT_RAD:
        return True
    g1, g2 = data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]
    others = np.concatenate([g2[g1 == ground], g1[g2 == ground]])
    return any(int(b) not in allowed_bodies for b in model.geom_bodyid[others])


def _check_fits(metadata: dict, source: str, obs_dim: int, model: mujoco.MjModel) -> None:
    """A ``ValueError`` naming ``source`` and the field unless the layout's dims add up to the graph's
    ``obs_dim`` and every joint of ``joint_names`` is a joint of ``model``."""
    dims = sum(int(t.get("dim", 0)) for t in metadata["observation"])
    if dims != obs_dim:
        raise ValueError(f"{source}: observation: the terms' dims add up to {dims}; expected the graph's "
                         f"obs_dim {obs_dim}")
    have = {model.joint(i).name for i in range(model.njnt)}
    if missing := [n for n in metadata["joint_names"] if n not in have]:
        raise ValueError(f"{source}: joint_names: {missing} are not joints of the robot's model, which has "
                         f"{sorted(have)}")


class Sim2Sim:
    """One robot in plain MuJoCo run by one exported policy; ``run`` gives the report."""

    def __init__(self, policy_path: str, robot_name: str | None = None):
        from legged_lab.io.policy_export import load_onnx_policy
        from legged_lab.robots import get_robot
        from legged_lab.sim.scene import SceneCfg, build_model, default_qpos, joint_indices

        if not Path(policy_path).is_file():
            raise ValueError(f"{policy_path}: no such policy file")
        self.policy = load_onnx_policy(policy_path)
        md = self.policy.metadata
        self.metadata, self.path = md, policy_path
        self.observe = ObservationBuilder(md, policy_path)
        self.torque = TorqueLaw(md)
        try:
            self.robot = get_robot(robot_name or md["robot"])
        except KeyError as e:
            raise ValueError(f"{'robot' if robot_name else policy_path + ': robot'}: {e.args[0]}") from None
        self.model = build_model(self.robot, SceneCfg(timestep=PHYSICS_DT_S))
        _check_fits(md, policy_path, self.policy.obs_dim, self.model)
        self.model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        self.data = mujoco.MjData(self.model)
        self.qpos0 = default_qpos(self.model, self.robot)
        self.jq, self.jv = joint_indices(self.model, md["joint_names"])
        base = self.model.body(self.robot.base_body).id
        joint = self.model.body_jntadr[base]
        self.base_qpos, self.base_qvel = self.model.jnt_qposadr[joint], self.model.jnt_dofadr[joint]
        self.default = np.asarray(md["default_joint_pos"], dtype=float)
        self.action_scale = np.asarray(md["action_scale"], dtype=float)
        self.decimation = max(1, int(round(float(md["control_dt"]) / PHYSICS_DT_S)))
        self.allowed = {self.model.body(b).id for b in self.robot.allowed_contact_bodies + self.robot.foot_bodies}
        self.ground = self.model.geom("ground").id
        # The model's motors are ordered like the robot config's joints; map the policy's order onto them.
        act_joint = [self.model.actuator_trnid[i, 0] for i in range(self.model.nu)]
        self.act_of_joint = np.array([act_joint.index(self.model.joint(n).id) for n in md["joint_names"]])

    def state(self) -> RobotState:
        return read_state(self.data, self.base_qpos, self.base_qvel, self.jq, self.jv)

    def reset(self) -> None:
        """Standing in the default pose, at rest."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.qpos0
        mujoco.mj_forward(self.model, self.data)

    def run(self, duration_s: float, pushes: int = 0, push_mps: float = 0.5, seed: int = 0) -> dict:
        """The report of ``duration_s`` of simulated time (see the module docstring)."""
        rng = np.random.default_rng(seed)
        schedule = command_schedule(self.metadata, duration_s, rng)
        starts = np.array([c["start_s"] for c in schedule])
        control_dt = self.decimation * PHYSICS_DT_S
        steps = int(round(duration_s / control_dt))
        push_steps = {int(round((i + 1) * steps / (pushes + 1))) for i in range(pushes)}
        lin_sq, yaw_sq, tau_sq, falls = [], [], [], 0
        self.reset()
        init_height = self.data.qpos[self.base_qpos + 2]
        last_action = np.zeros(len(self.default))
        t_episode, counted_from = 0.0, SETTLE_AFTER_RESET_S
        for k in range(steps):
            t = k * control_dt
            index = int(np.searchsorted(starts, t, side="right")) - 1
            command = np.asarray(schedule[index]["command"])
            if t - starts[index] < SETTLE_AFTER_COMMAND_S:
                counted_from = max(counted_from, t_episode + starts[index] + SETTLE_AFTER_COMMAND_S - t)
            if k in push_steps:
                angle = rng.uniform(0.0, 2.0 * math.pi)
                self.data.qvel[self.base_qvel : self.base_qvel + 2] += push_mps * np.array([math.cos(angle), math.sin(angle)])
                counted_from = max(counted_from, t_episode + SETTLE_AFTER_PUSH_S)
            s = self.state()
            if t_episode >= counted_from:
                lin_sq.append(float(np.sum((command[:2] - s.base_lin_vel_b[:2]) ** 2)))
                yaw_sq.append(float((command[2] - s.base_ang_vel_b[2]) ** 2))
            action = np.asarray(self.policy(self.observe(s, command, last_action, t_episode)), dtype=float)
            last_action = action
            q_target = self.default + self.action_scale * action
            for _ in range(self.decimation):
                tau = self.torque(q_target, self.data.qpos[self.jq], self.data.qvel[self.jv])
                self.data.ctrl[self.act_of_joint] = tau
                tau_sq.append(tau @ tau / len(tau))
                mujoco.mj_step(self.model, self.data)
            t_episode += control_dt
            if _fallen(self.model, self.data, self.state(), init_height, self.allowed, self.ground):
                falls += 1
                self.reset()
                last_action = np.zeros(len(self.default))
                t_episode, counted_from = 0.0, SETTLE_AFTER_RESET_S
        return self._report(duration_s, pushes, push_mps, seed, schedule, lin_sq, yaw_sq, tau_sq, falls)

    def _report(self, duration_s, pushes, push_mps, seed, schedule, lin_sq, yaw_sq, tau_sq, falls) -> dict:
        def rms(values):
            return math.sqrt(sum(values) / len(values)) if values else None

        return {"policy": str(self.path), "robot": self.robot.name, "duration_s": duration_s,
                "physics_dt_s": PHYSICS_DT_S, "control_dt_s": self.decimation * PHYSICS_DT_S,
                "integrator": "implicitfast", "torque_limit_from": "actuator" if self.torque.stall is not None else "torque_limit",
                "pushes": pushes, "push_mps": push_mps, "seed": seed, "tracked_steps": len(lin_sq),
                "lin_vel_rms_error_mps": rms(lin_sq), "yaw_rate_rms_error_radps": rms(yaw_sq),
                "falls": falls, "falls_per_min": falls / (duration_s / 60.0), "torque_rms_Nm": rms(tau_sq),
                "commands": schedule}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(__doc__)
        return 0 if argv else 2
    try:
        path, args = argv[0], key_values(argv[1:], __doc__)
        if unknown := sorted(set(args) - KEYS):
            raise ValueError(f"unknown keys {unknown}; expected some of {sorted(KEYS)}")
        duration = number(args, "duration_s", 30.0, "s", lowest=0.0)
        pushes = int(number(args, "pushes", 0, integer=True, lowest=0, above=False))
        push_mps = number(args, "push_mps", 0.5, "m/s", lowest=0.0, above=False)
        seed = int(number(args, "seed", 0, integer=True))
        if "out" in args:
            refuse_to_replace([args["out"]], args)
        report = Sim2Sim(path, args.get("robot")).run(duration, pushes, push_mps, seed)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = json.dumps(report, indent=2)
    print(text)
    if "out" in args:
        Path(args["out"]).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
