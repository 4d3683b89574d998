"""MuJoCo rollout that tracks a jump plan, and the success check.

The scene is ``legged_lab.sim.scene.build_spec`` (torque motors, ground) plus the command's
obstacle as a box geom. The robot starts in the plan's first configuration. At every physics step
the joint torques are joint PD (``KP``, ``KD``; ``legged_lab.actuators.pd_torque`` on numpy arrays)
on the plan's joint positions and velocities (linearly interpolated / held per interval) plus
feedforward torques, clipped to the torque limits (``clip_torque``):

* the ground reaction forces of the feet the plan has in contact, tau_ff = -J_i(q)^T f_i, with
  J_i MuJoCo's translational Jacobian of foot sphere i at the current state; the forces can get a
  CoM feedback term m (Kp (c_plan - c) + Kd (v_plan - v)) shared by the stance feet, before
  take-off (``COM_GAINS``, off by default) and after touch-down (``LANDING_COM_GAINS``);
* the leg rows of MuJoCo's inverse dynamics (mj_rne) at the plan's CoM acceleration (gravity and
  the legs' own inertia), the joints' passive damping, armature and friction loss.

With ``touchdown_event``, a foot touching the ground during the planned flight makes the plan
clock jump to the touch-down node (off by default). Before take-off the stance legs use the soft
``PUSH_GAINS``. After the plan ends the controller holds its last joint pose (feedforward:
the weight shared by the four feet) for ``hold`` seconds.

A jump succeeds when, at the end of the rollout, the CoM lies in the landing square, the heading is
within the landing tolerance of ``final_yaw``, the base is upright and at a standing-like height,
and during the whole rollout nothing but the feet and lower legs touched the ground and nothing
touched the obstacle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from legged_lab.actuators import clip_torque, pd_torque
from legged_lab.sim.scene import SceneCfg, build_spec, joint_indices

from .command import LANDING_TOL, YAW_TOL, JumpCommand
from .heuristic import Trajectory, rot_rpy
from .model import TrajoptModel

UPRIGHT_MIN = np.cos(0.5)  # base z axis . world z
MIN_HEIGHT_FRACTION = 0.6  # final base height over the standing base height
KP = 60.0  # N·m/rad, tracking PD (None: the robot config's gains)
KD = 1.5  # N·m·s/rad
SWING_GAINS = None  # (kp, kd) for legs the plan has in the air (None: KP, KD)
# CoM feedback (1/s², 1/s; None: pure feedforward). Before take-off it cost the jumps 0.24 m/s of
# take-off vertical speed (it throttled the force in the last 0.03 s of the push, where the robot runs
# ahead of the plan); off, the speed is within 0.04 m/s. After touch-down it holds the plan's
# deceleration, which the higher obstacle flights need. Chosen on the dataset's 677 converged plans
# (seeds 0-699, not the benchmark's; experiments/jump_warmstart/controller_sweep.json): landed 503
# (0 of 106 obstacle jumps) with (300, 40) before take-off only, 517 (15 of 106) with these, the
# most obstacle landings of the pairs tried with the flat ones kept (502 of 571).
COM_GAINS = None
LANDING_COM_GAINS = (150.0, 20.0)
# Joint PD of the stance legs before take-off (N·m/rad, N·m·s/rad). Soft on purpose: the push is
# made by the feedforward ground forces; with KP / KD there the PD (stepping with the per-interval
# planned joint speeds) fought them, the ground force spiked at each interval start and died
# before its end, the feet left early and the jumps landed 0.1-0.2 m short.
PUSH_GAINS = (15.0, 0.4)
# Jump the plan clock to touch-down when a foot lands early. Off: with the soft push the flights
# come out as planned, and the jump cut the landing phase short (30 sampled plans: 25 land with it
# off, fewer with it on).
TOUCHDOWN_EVENT = False


@dataclass
class SimResult:
    success: bool
    reasons: list[str] = field(default_factory=list)
    final_com: np.ndarray = None
    final_yaw: float = 0.0
    upright: float = 0.0
    base_height: float = 0.0
    max_torque_fraction: float = 0.0
    body_contact: str | None = None
    obstacle_contact: str | None = None

    def summary(self) -> str:
        tag = "SUCCESS" if self.success else "FAIL (" + "; ".join(self.reasons) + ")"
        return (f"{tag}: final CoM ({self.final_com[0]:.3f}, {self.final_com[1]:.3f}, {self.final_com[2]:.3f}) m, "
                f"yaw {self.final_yaw:.3f} rad, upright {self.upright:.3f}, base height {self.base_height:.3f} m")


def _quat_from_rpy(rpy) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot_rpy(rpy).ravel())
    return quat


def _com_velocity(m: mujoco.MjModel, d: mujoco.MjData, base_id: int) -> np.ndarray:
    """Linear velocity of the robot's centre of mass (subtree of the base), world frame."""
    mujoco.mj_subtreeVel(m, d)  # subtree velocities are computed on demand only
    return d.subtree_linvel[base_id].copy()


def build_scene(model: TrajoptModel, cmd: JumpCommand) -> mujoco.MjModel:
    spec = build_spec(model.robot, SceneCfg(timestep=0.002))
    if cmd.has_obstacle:
        (x0, x1), (y0, y1), (z0, z1) = cmd.obstacle_box()
        spec.worldbody.add_geom(name="obstacle", type=mujoco.mjtGeom.mjGEOM_BOX,
                                pos=[(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2],
                                size=[(x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2], rgba=[0.8, 0.3, 0.2, 1])
    return spec.compile()


def _foot_spheres(m: mujoco.MjModel, robot) -> list[int]:
    """The lowest colliding sphere geom of each foot body."""
    foot_geoms = []
    for fb in robot.foot_bodies:
        bid = m.body(fb).id
        spheres = [g for g in range(m.ngeom) if m.geom_bodyid[g] == bid and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
                   and (m.geom_contype[g] or m.geom_conaffinity[g])]
        foot_geoms.append(min(spheres, key=lambda g: m.geom_pos[g][2]))
    return foot_geoms


def _plan_reference(model: TrajoptModel, traj: Trajectory, m, d, base_id: int, t: float, first_flight: int,
                    first_landing: int | None, com_gains, landing_com_gains):
    """The plan at time ``t`` (before its end): interval k, joint reference q (12,) rad and qd (12,)
    rad/s, foot forces (12,) N with the CoM feedback of the phase, joint accelerations (12,) rad/s²."""
    times = traj.times
    k = min(int(np.searchsorted(times, t, side="right")) - 1, len(traj.dt) - 1)
    s = (t - times[k]) / traj.dt[k]
    q_ref = (1 - s) * traj.q[:, k] + s * traj.q[:, k + 1]
    qd_ref = traj.qd[:, k]
    forces = traj.f[:, k] * np.repeat(traj.contact[k], 3)
    gains = (com_gains if k < first_flight else
             landing_com_gains if first_landing is not None and k >= first_landing else None)
    if gains is not None and traj.contact[k].any():
        # CoM feedback: the plan's CoM at t (exact for the interval's held forces), the error
        # turned into an extra force shared by the stance feet
        a = traj.f[:, k].reshape(4, 3).sum(0) / model.mass - np.array([0, 0, 9.81])
        tau_k = t - times[k]
        c_ref = traj.c[:, k] + traj.v[:, k] * tau_k + 0.5 * a * tau_k**2
        v_ref = traj.v[:, k] + a * tau_k
        com_v = _com_velocity(m, d, base_id)
        extra = model.mass * (gains[0] * (c_ref - d.subtree_com[base_id]) + gains[1] * (v_ref - com_v))
        forces = forces + np.tile(extra / traj.contact[k].sum(), 4) * np.repeat(traj.contact[k], 3)
    qdd_ref = (traj.qd[:, k + 1] - traj.qd[:, k]) / traj.dt[k] if k + 1 < len(traj.dt) else np.zeros(12)
    return k, q_ref, qd_ref, forces, qdd_ref


def _add_feedforward(tau, m, d, d_id, model: TrajoptModel, vadr, free_dof: int, foot_geoms, forces, qd_ref, qdd_ref,
                     ff_qdd: float, inverse_dynamics: bool) -> None:
    """Add to ``tau`` (12,) N·m, in place: the inverse-dynamics terms and -J_i^T f_i of each foot."""
    if inverse_dynamics:
        # leg rows of M qacc + bias at the planned accelerations (base: the plan's CoM acceleration),
        # plus the model's passive joint damping, armature and friction loss
        rne = np.zeros(m.nv)
        d_id.qpos[:], d_id.qvel[:] = d.qpos, d.qvel
        d_id.qacc[:] = 0.0
        d_id.qacc[free_dof: free_dof + 3] = forces.reshape(4, 3).sum(0) / model.mass - np.array([0, 0, 9.81])
        d_id.qacc[vadr] = qdd_ref * ff_qdd
        mujoco.mj_kinematics(m, d_id)
        mujoco.mj_comPos(m, d_id)
        mujoco.mj_rne(m, d_id, 1, rne)
        tau += rne[vadr] + m.dof_damping[vadr] * d.qvel[vadr] + m.dof_armature[vadr] * d_id.qacc[vadr]
        tau += m.dof_frictionloss[vadr] * np.sign(qd_ref)
    jac = np.zeros((3, m.nv))
    for i, g in enumerate(foot_geoms):
        fi = forces[3 * i: 3 * i + 3]
        if not fi.any():
            continue
        mujoco.mj_jac(m, d, jac, None, d.geom_xpos[g], m.geom_bodyid[g])
        tau -= jac[:, vadr].T @ fi * (np.arange(12) // 3 == i)


def _scan_contacts(result: SimResult, m, d, t: float, ground: int, obstacle: int, foot_geoms, allowed) -> bool:
    """Record the first forbidden ground or obstacle contact in ``result``; True if a foot touches the ground."""
    feet_down = False
    for c in d.contact[: d.ncon]:
        g1, g2 = c.geom1, c.geom2
        if ground in (g1, g2) and (g1 in foot_geoms or g2 in foot_geoms):
            feet_down = True
        for env, other in ((g1, g2), (g2, g1)):
            if env == obstacle and result.obstacle_contact is None:
                result.obstacle_contact = f"{m.body(m.geom_bodyid[other]).name} at t={t:.3f}s"
            if env == ground and m.geom_bodyid[other] not in allowed and result.body_contact is None:
                result.body_contact = f"{m.body(m.geom_bodyid[other]).name} at t={t:.3f}s"
    return feet_down


def _log_step(log: dict, m, d, t: float, base_id: int, foot_geoms, ground: int, tau) -> None:
    log["t"].append(t)
    log["com"].append(d.subtree_com[base_id].copy())
    log["qpos"].append(d.qpos.copy())
    log["qvel"].append(d.qvel.copy())
    grf = np.zeros(12)
    for ci, c in enumerate(d.contact[: d.ncon]):
        for i, g in enumerate(foot_geoms):
            if ground in (c.geom1, c.geom2) and g in (c.geom1, c.geom2):
                cf = np.zeros(6)
                mujoco.mj_contactForce(m, d, ci, cf)
                grf[3 * i: 3 * i + 3] += c.frame.reshape(3, 3).T @ cf[:3]
    log["grf"].append(grf)
    log["tau"].append(d.ctrl.copy())
    log["tau_cmd"].append(tau.copy())


def _judge(result: SimResult, d, base_id: int, cmd: JumpCommand, robot, max_frac: float) -> None:
    """Fill ``result`` from the final state and the success criteria (module docstring)."""
    com = d.subtree_com[base_id].copy()
    xmat = d.xmat[base_id].reshape(3, 3)
    yaw = float(np.arctan2(xmat[1, 0], xmat[0, 0]))
    result.final_com, result.final_yaw, result.upright = com, yaw, float(xmat[2, 2])
    result.base_height = float(d.xpos[base_id][2])
    result.max_torque_fraction = max_frac
    tx, ty = cmd.landing_target()
    if abs(com[0] - tx) > LANDING_TOL or abs(com[1] - ty) > LANDING_TOL:
        short = "short" if com[0] < tx - LANDING_TOL else ("long" if com[0] > tx + LANDING_TOL else "sideways")
        result.reasons.append(f"outside the landing zone ({short}: CoM at x={com[0]:.3f}, y={com[1]:.3f} m, "
                              f"target ({tx:.3f}, {ty:.3f}) ± {LANDING_TOL} m)")
    if abs(np.angle(np.exp(1j * (yaw - cmd.final_yaw)))) > YAW_TOL:
        result.reasons.append(f"heading {yaw:.3f} rad, wanted {cmd.final_yaw:.3f} ± {YAW_TOL}")
    if result.upright < UPRIGHT_MIN:
        result.reasons.append(f"not upright (base z axis . world z = {result.upright:.3f})")
    if result.base_height < MIN_HEIGHT_FRACTION * robot.init_base_height:
        result.reasons.append(f"base too low ({result.base_height:.3f} m)")
    if result.body_contact:
        result.reasons.append(f"body touched the ground ({result.body_contact})")
    if result.obstacle_contact:
        result.reasons.append(f"hit the obstacle ({result.obstacle_contact})")
    result.success = not result.reasons


def rollout(model: TrajoptModel, traj: Trajectory, cmd: JumpCommand, kp: float | None = KP, kd: float | None = KD,
            hold: float = 1.0, record: bool = False, inverse_dynamics: bool = True, ff_qdd: float = 0.0,
            com_gains: tuple[float, float] | None = COM_GAINS, touchdown_event: bool = TOUCHDOWN_EVENT,
            swing_gains: tuple[float, float] | None = SWING_GAINS,
            push_gains: tuple[float, float] | None = PUSH_GAINS,
            landing_com_gains: tuple[float, float] | None = LANDING_COM_GAINS):
    """Simulate the tracking controller; returns (SimResult, log dict or None)."""
    robot = model.robot
    m = build_scene(model, cmd)
    d = mujoco.MjData(m)
    qadr, vadr = joint_indices(m, robot.joint_names)
    kp_v = np.full(12, kp) if kp is not None else np.array(robot.per_joint(robot.kp, "kp"))
    kd_v = np.full(12, kd) if kd is not None else np.array(robot.per_joint(robot.kd, "kd"))
    base_id = m.body(robot.base_body).id
    free_adr = m.jnt_qposadr[m.body_jntadr[base_id]]
    base0 = traj.base_pos(model)[:, 0]
    d.qpos[free_adr: free_adr + 3] = base0
    d.qpos[free_adr + 3: free_adr + 7] = _quat_from_rpy(traj.rpy[:, 0])
    d.qpos[qadr] = traj.q[:, 0]
    mujoco.mj_forward(m, d)

    foot_geoms = _foot_spheres(m, robot)
    ground = m.geom("ground").id
    obstacle = m.geom("obstacle").id if cmd.has_obstacle else -1
    allowed = {m.body(b).id for b in robot.allowed_contact_bodies}
    tau_lim = model.tau_limit

    times = traj.times
    airborne = np.flatnonzero(~traj.contact[:-1].any(axis=1))
    first_flight = int(airborne[0]) if len(airborne) else len(traj.dt)
    first_landing = int(airborne[-1]) + 1 if len(airborne) else None
    t_end = times[-1]
    n_steps = int(round((t_end + hold) / m.opt.timestep))  # early touch-down shortens the plan part; the hold then lasts longer
    hold_f = np.tile([0.0, 0.0, model.mass * 9.81 / 4], 4)
    d_id = mujoco.MjData(m)
    free_dof = m.jnt_dofadr[m.body_jntadr[base_id]]
    result = SimResult(success=False)
    log = {"t": [], "com": [], "qpos": [], "qvel": [], "grf": [], "tau": [], "tau_cmd": []} if record else None
    max_frac = 0.0
    t_touchdown = times[first_landing] if first_landing is not None else None
    offset = 0.0  # plan time minus simulation time; set when the feet touch down early
    feet_down = False
    for step in range(n_steps):
        t = step * m.opt.timestep + offset
        if touchdown_event and t_touchdown is not None and times[first_flight] < t < t_touchdown and feet_down:
            offset += t_touchdown - t  # contact detected before the plan's touch-down: jump to the landing phase
            t = t_touchdown
        if t < t_end:
            k, q_ref, qd_ref, forces, qdd_ref = _plan_reference(model, traj, m, d, base_id, t, first_flight,
                                                                first_landing, com_gains, landing_com_gains)
        else:
            q_ref, qd_ref, forces, qdd_ref = traj.q[:, -1], np.zeros(12), hold_f, np.zeros(12)
        kp_now, kd_now = kp_v.copy(), kd_v.copy()
        if swing_gains is not None and t < t_end:
            swing = ~np.repeat(traj.contact[k], 3)
            kp_now[swing], kd_now[swing] = swing_gains
        if push_gains is not None and t < t_end and k < first_flight:
            stance = np.repeat(traj.contact[k], 3)
            kp_now[stance], kd_now[stance] = push_gains
        tau = pd_torque(q_ref, d.qpos[qadr], d.qvel[vadr], kp_now, kd_now, qd_ref)
        _add_feedforward(tau, m, d, d_id, model, vadr, free_dof, foot_geoms, forces, qd_ref, qdd_ref, ff_qdd,
                         inverse_dynamics)
        max_frac = max(max_frac, float(np.max(np.abs(tau) / tau_lim)))
        d.ctrl[:] = clip_torque(tau, tau_lim)
        mujoco.mj_step(m, d)
        feet_down = _scan_contacts(result, m, d, t, ground, obstacle, foot_geoms, allowed)
        if record:
            _log_step(log, m, d, t, base_id, foot_geoms, ground, tau)
    _judge(result, d, base_id, cmd, robot, max_frac)
    return result, log
