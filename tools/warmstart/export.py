"""Export verified jumps as reference frames for the RL jump task (``tasks/jumping``).

Each kept plan of a dataset is replayed by the MuJoCo tracking rollout of
``tools.trajopt.simulate`` (the same rollout that verified it) and sampled at the task's control
rate. Per jump and frame f (time f * control_dt from the start of the push, "take-off
preparation"): ``qpos`` / ``qvel`` (the full MuJoCo state; joints in the model's order), ``joint_torque``
(config joint order; the torque is the mean the tracking controller applied over
the control step f -> f + 1), ``feet_pos`` (foot body origins, world), ``contact`` (the plan's
contact schedule). Frames past a jump's ``length`` repeat its last frame. The file is plain numpy
(float32), so the task needs neither CasADi nor Pinocchio.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np

from tools.trajopt.command import LANDING_TOL, RANGES, YAW_TOL
from tools.trajopt.model import load as load_model
from tools.trajopt.schedule import Schedule
from tools.trajopt.simulate import _quat_from_rpy, rollout

from . import dataset
from .encoding import Layout, time_steps
from .sampling import from_array

HOLD_S = 0.6  # s of standing after the plan ends that each episode keeps (the landing must settle)
FORMAT = "legged_lab jump references v1"


def _frames_of(model, traj, cmd, control_dt: float, physics_dt: float):
    res, log = rollout(model, traj, cmd, record=True, hold=HOLD_S + control_dt)
    from legged_lab.sim.scene import joint_indices
    from tools.trajopt.simulate import build_scene

    mm = build_scene(model, cmd)
    if abs(mm.opt.timestep - physics_dt) > 1e-12:
        raise ValueError(f"export: rollout timestep {mm.opt.timestep} s, task physics_dt {physics_dt} s")
    qadr, vadr = joint_indices(mm, model.robot.joint_names)
    dec = int(round(control_dt / physics_dt))
    qpos = np.array(log["qpos"])
    qvel = np.array(log["qvel"])
    tau = np.array(log["tau"])
    n_frames = int(np.floor((traj.times[-1] + HOLD_S) / control_dt)) + 1
    d = mujoco.MjData(mm)
    base_id = mm.body(model.robot.base_body).id
    free = mm.jnt_qposadr[mm.body_jntadr[base_id]]
    q0 = np.zeros(mm.nq)
    q0[free: free + 3] = traj.base_pos(model)[:, 0]
    q0[free + 3: free + 7] = _quat_from_rpy(traj.rpy[:, 0])
    q0[qadr] = traj.q[:, 0]
    qp = np.vstack([q0, qpos[dec - 1:: dec]])[:n_frames]
    qv = np.vstack([np.zeros(mm.nv), qvel[dec - 1:: dec]])[:n_frames]
    tq = tau[: n_frames * dec].reshape(n_frames, dec, -1).mean(1)
    feet_ids = [mm.body(b).id for b in model.robot.foot_bodies]
    feet = np.zeros((n_frames, len(feet_ids), 3))
    for f in range(n_frames):
        d.qpos[:] = qp[f]
        mujoco.mj_kinematics(mm, d)
        feet[f] = d.xpos[feet_ids]
    times = np.arange(n_frames) * control_dt
    k = np.clip(np.searchsorted(traj.times, times, side="right") - 1, 0, len(traj.dt))
    contact = traj.contact[k]
    return res, {"qpos": qp, "qvel": qv, "joint_torque": tq,
                 "feet_pos": feet, "contact": contact.astype(np.float64)}, traj.times[-1]


def select_rows(seeds: np.ndarray, heights: np.ndarray, max_jumps: int | None,
                obstacle_share: float | None = None) -> list[int]:
    """Indices of the jumps to export, in seed order: the first ``max_jumps`` by seed, or with
    ``obstacle_share`` that share of the slots for the first obstacle jumps (height > 0, as many as
    there are) and the rest for the first flat ones. ``seeds``, ``heights``: (n,)."""
    order = np.argsort(seeds, kind="stable")
    slots = len(order) if max_jumps is None else min(max_jumps, len(order))
    if obstacle_share is None:
        return [int(i) for i in order[:slots]]
    obstacle = heights[order] > 0
    n_obstacle = min(int(obstacle.sum()), int(round(obstacle_share * slots)))
    picked = list(order[obstacle][:n_obstacle]) + list(order[~obstacle][: slots - n_obstacle])
    return sorted((int(i) for i in picked), key=lambda i: seeds[i])


def export(data_dir: str, out_path: str, robot: str = "mini_cheetah", control_dt: float = 0.01,
           physics_dt: float = 0.002, max_jumps: int | None = 200, obstacle_share: float | None = None) -> dict:
    """Write the first ``max_jumps`` kept jumps of ``data_dir`` (by seed) to ``out_path`` (.npz); ~35 kB a jump.

    ``obstacle_share`` (0-1): at most this share of the slots goes to the first obstacle jumps, at
    least as many as there are (or the slots), the rest to the first flat ones; None takes jumps in
    seed order whatever they are. Obstacle jumps are rare among the kept ones, and a library in seed
    order leaves the task few to learn from."""
    if obstacle_share is not None and not 0.0 <= obstacle_share <= 1.0:
        raise ValueError(f"export: obstacle_share={obstacle_share}; expected a share in [0, 1]")
    data = dataset.load(data_dir)
    if len(data["seed"]) == 0:
        raise ValueError(f"{data_dir}: no kept jumps to export")
    model = load_model(robot)
    schedule = Schedule()
    layout = Layout(schedule, model.n_joints)
    if data["traj"].shape[1] != layout.size:
        raise ValueError(f"{data_dir}: trajectories of size {data['traj'].shape[1]}, this schedule needs {layout.size}")
    rows = select_rows(data["seed"], data["command"][:, 2], max_jumps, obstacle_share)
    per, kept = [], []
    for i in rows:
        cmd = from_array(data["command"][i])
        traj = layout.decode(data["traj"][i].astype(np.float64), time_steps(model, cmd, schedule))
        res, fr, duration = _frames_of(model, traj, cmd, control_dt, physics_dt)
        if not res.success:  # float32 storage of the plan can flip a marginal verdict; keep only what verifies
            continue
        per.append((cmd, fr, duration))
        kept.append(int(data["seed"][i]))
    lengths = np.array([len(fr["qpos"]) for _, fr, _ in per])
    t_max = int(lengths.max())
    arrays = {}
    for key in per[0][1]:
        stack = []
        for _, fr, _ in per:
            a = fr[key]
            pad = np.repeat(a[-1:], t_max - len(a), axis=0)
            stack.append(np.concatenate([a, pad]))
        arrays[key] = np.stack(stack).astype(np.float32)
    commands = np.stack([np.array([c.distance, c.yaw, c.height, c.jump, c.final_yaw]) for c, _, _ in per])
    meta = {"format": FORMAT, "robot": robot, "control_dt": control_dt, "physics_dt": physics_dt, "hold_s": HOLD_S,
            "landing_tol_m": LANDING_TOL, "yaw_tol_rad": YAW_TOL, "source": data_dir, "seeds": kept, "obstacle_share": obstacle_share,
            "command_names": ["distance", "yaw", "height", "jump", "final_yaw"],
            "command_ranges": {k: [lo, hi] for k, (lo, hi, _, _) in RANGES.items()},
            "joint_names": list(model.robot.joint_names), "foot_bodies": list(model.robot.foot_bodies)}
    np.savez_compressed(out_path, commands=commands.astype(np.float32), length=lengths,
                        plan_duration=np.array([d for _, _, d in per], dtype=np.float32),
                        meta=np.array(json.dumps(meta)), **arrays)
    return {"jumps": len(per), "frames": t_max, "dropped": len(rows) - len(per)}
