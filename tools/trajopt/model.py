"""Robot model for trajectory optimization: one source of truth, the corrected MuJoCo model.

The Pinocchio model is built from the compiled MjModel of ``legged_lab.sim.scene.build_model``
(body placements, joint axes, masses and inertias), so the ``spec_edit`` corrections of
``assets/`` (e.g. the Mini Cheetah's 9 kg trunk) hold here too. The installed Pinocchio has no
``pinocchio.casadi``, so the symbolic kinematics (feet, knees, hips, centre of mass, leg Jacobians)
are our own CasADi forward kinematics, written from the *Pinocchio* model's joint placements,
axes and inertias; ``tests/trajopt/test_model.py`` checks them against Pinocchio and MuJoCo.

Conventions: the base frame is the robot's base body; joint vectors are 12-long in the robot
config's joint order (FR, FL, RR, RL x hip, thigh, calf); "foot point" is the centre of the foot
sphere (its radius is ``foot_radius``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin

from legged_lab.robots import RobotCfg, get_robot
from legged_lab.sim.scene import build_model

GRAVITY = 9.81
# The robots the jump model (feet, knees, leg-safe joint box) is set up and tested for.
ROBOTS = ("mini_cheetah", "go1")
KNEE_MIN = 0.5  # rad: planned knees stay this bent; near straight, the static torque of a stance leg vanishes, so plans
# pushed to a straight knee at take-off that no tracking controller could reach in time


def _rotation(axis: np.ndarray, angle):
    """Rodrigues rotation about a unit axis; works on floats and CasADi symbols."""
    k = ca.DM(np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]]))
    return ca.DM.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


def euler_zyx_to_matrix(rpy):
    """World-from-base rotation R = Rz(yaw) Ry(pitch) Rx(roll); rpy = (roll, pitch, yaw). CasADi."""
    r, p, y = rpy[0], rpy[1], rpy[2]
    cr, sr, cp, sp, cy, sy = ca.cos(r), ca.sin(r), ca.cos(p), ca.sin(p), ca.cos(y), ca.sin(y)
    return ca.vertcat(
        ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        ca.horzcat(-sp, cp * sr, cp * cr),
    )


def euler_rates_from_omega(rpy, omega_world):
    """ZYX Euler-angle rates from the world-frame angular velocity. CasADi."""
    p, y = rpy[1], rpy[2]
    cp = ca.cos(p)
    # omega_world = E(rpy) @ rpy_dot with E = [[cy*cp, -sy, 0], [sy*cp, cy, 0], [-sp, 0, 1]] (columns: roll, pitch, yaw rates)
    cy, sy, sp = ca.cos(y), ca.sin(y), ca.sin(p)
    wx, wy, wz = omega_world[0], omega_world[1], omega_world[2]
    roll_dot = (cy * wx + sy * wy) / cp
    pitch_dot = -sy * wx + cy * wy
    yaw_dot = wz + sp * roll_dot
    return ca.vertcat(roll_dot, pitch_dot, yaw_dot)


@dataclass
class TrajoptModel:
    """Pinocchio model, CasADi kinematics and the constants the optimizer needs."""

    robot: RobotCfg
    mj_model: mujoco.MjModel
    pin_model: pin.Model
    mass: float
    foot_radius: float
    q_default: np.ndarray  # (12,) joint order
    q_lower: np.ndarray  # (12,) box used by the optimizer (model range intersected with a leg-safe box)
    q_upper: np.ndarray
    qd_limit: np.ndarray  # (12,) rad/s
    tau_limit: np.ndarray  # (12,) N·m
    base_height: float  # default standing base height, m
    inertia_nominal: np.ndarray  # (3, 3) centroidal rotational inertia at the default pose, base axes, kg·m²
    com_default: np.ndarray  # (3,) CoM in the base frame at the default pose
    pin_joint_ids: list[int] = field(default_factory=list)  # Pinocchio joint id of each config joint
    foot_frame_ids: list[int] = field(default_factory=list)
    # CasADi functions of q (12,), all in the base frame:
    feet_fn: ca.Function = None  # q -> (3, 4) foot-sphere centres
    knees_fn: ca.Function = None  # q -> (3, 4) knee (calf joint) positions
    hips_fn: ca.Function = None  # q -> (3, 4) hip (abduction joint) positions
    com_fn: ca.Function = None  # q -> (3,) centre of mass
    leg_jac_fn: ca.Function = None  # q -> (3, 12) d foot_i / d q_leg_i, stacked legs [J_FR | J_FL | J_RR | J_RL]
    feet_jac_fn: ca.Function = None  # q -> (feet_fn(q), leg_jac_fn(q)) in one call (the heuristic's IK loop)

    @property
    def n_joints(self) -> int:
        return len(self.robot.joint_names)

    def pin_q(self, q_joints: np.ndarray, base_pos=(0.0, 0.0, 0.0), base_quat_xyzw=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
        """Pinocchio configuration (free flyer + joints) from a config-order joint vector."""
        q = pin.neutral(self.pin_model)
        q[:3] = base_pos
        q[3:7] = base_quat_xyzw
        for i, jid in enumerate(self.pin_joint_ids):
            q[self.pin_model.joints[jid].idx_q] = q_joints[i]
        return q


def _inertia_of_body(m: mujoco.MjModel, b: int) -> pin.Inertia:
    quat = m.body_iquat[b]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    rot = rot.reshape(3, 3)
    return pin.Inertia(float(m.body_mass[b]), m.body_ipos[b].copy(), rot @ np.diag(m.body_inertia[b]) @ rot.T)


def _placement(m: mujoco.MjModel, b: int) -> pin.SE3:
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.body_quat[b])
    return pin.SE3(rot.reshape(3, 3), m.body_pos[b].copy())


def pinocchio_from_mujoco(m: mujoco.MjModel, base_body: str) -> pin.Model:
    """Pinocchio model (free-flyer base) with the MjModel's kinematic tree, masses and inertias.

    Bodies without a joint are welded to their parent joint (inertia appended, a body frame added).
    Each body gets a frame named after it; joints keep their MuJoCo names.
    """
    model = pin.Model()
    base = m.body(base_body).id
    joint_of_body = {0: 0}
    frame_of_body = {}
    place_in_joint = {0: pin.SE3.Identity()}  # body frame placement relative to its Pinocchio joint frame

    order = [b for b in range(1, m.nbody)]
    for b in order:
        parent = m.body_parentid[b]
        if b == base:
            jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
            joint_of_body[b], place_in_joint[b] = jid, pin.SE3.Identity()
        elif parent not in joint_of_body:
            continue  # not in the robot's subtree
        else:
            pj = joint_of_body[parent]
            placement = place_in_joint[parent] * _placement(m, b)
            hinges = [j for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])] if m.body_jntnum[b] else []
            if len(hinges) > 1:
                raise ValueError(f"body {m.body(b).name!r}: more than one joint")
            if hinges:
                j = hinges[0]
                if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                    raise ValueError(f"joint {m.joint(j).name!r}: only hinge joints below the base")
                jpos = m.jnt_pos[j].copy()
                axis = m.jnt_axis[j] / np.linalg.norm(m.jnt_axis[j])
                jplace = placement * pin.SE3(np.eye(3), jpos)
                jmodel = pin.JointModelRevoluteUnaligned(float(axis[0]), float(axis[1]), float(axis[2]))
                jid = model.addJoint(pj, jmodel, jplace, m.joint(j).name)
                lo, hi = (m.jnt_range[j] if m.jnt_limited[j] else (-np.pi * 4, np.pi * 4))
                model.lowerPositionLimit[model.joints[jid].idx_q] = lo
                model.upperPositionLimit[model.joints[jid].idx_q] = hi
                joint_of_body[b], place_in_joint[b] = jid, pin.SE3(np.eye(3), -jpos)
            else:
                joint_of_body[b], place_in_joint[b] = pj, placement
        jid = joint_of_body[b]
        if m.body_mass[b] > 0:
            model.appendBodyToJoint(jid, _inertia_of_body(m, b), place_in_joint[b])
        parent_frame = model.getFrameId(model.names[jid], pin.FrameType.JOINT) if jid > 0 else 0
        frame_of_body[b] = model.addFrame(
            pin.Frame(m.body(b).name, jid, parent_frame, place_in_joint[b], pin.FrameType.BODY))
    return model


def _foot_sphere(m: mujoco.MjModel, body: str) -> tuple[np.ndarray, float]:
    """Centre (in the body frame) and radius of the lowest collision sphere of a foot body."""
    bid = m.body(body).id
    spheres = [g for g in range(m.ngeom) if m.geom_bodyid[g] == bid and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
               and (m.geom_contype[g] or m.geom_conaffinity[g])]
    if not spheres:
        raise ValueError(f"foot body {body!r}: no collision sphere")
    g = min(spheres, key=lambda g: m.geom_pos[g][2])
    return m.geom_pos[g].copy(), float(m.geom_size[g][0])


def _leg_safe_box(robot: RobotCfg, q_default: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Joint box for planning: the model's range intersected with a box around the default pose.

    Abduction: default ± 0.6 rad; thigh: default ± 1.6 rad; knee: kept on its default side of
    straight (|q| in [KNEE_MIN, 2.7] rad), which matters for models whose knee is unlimited.
    """
    lo, hi = lo.copy(), hi.copy()
    for i, name in enumerate(robot.joint_names):
        d = q_default[i]
        if name.endswith("hip_joint"):
            box = (d - 0.6, d + 0.6)
        elif name.endswith("thigh_joint"):
            box = (d - 1.6, d + 1.6)
        else:
            box = (KNEE_MIN, 2.7) if d > 0 else (-2.7, -KNEE_MIN)
        lo[i], hi[i] = max(lo[i], box[0]), min(hi[i], box[1])
    return lo, hi


def load(robot_name: str = "mini_cheetah") -> TrajoptModel:
    if robot_name not in ROBOTS:
        raise ValueError(f"robot: the jump model is set up for {' and '.join(sorted(ROBOTS))}, got {robot_name!r}")
    robot = get_robot(robot_name)
    m = build_model(robot)
    pm = pinocchio_from_mujoco(m, robot.base_body)
    pin_ids = [pm.getJointId(n) for n in robot.joint_names]
    if any(j >= pm.njoints for j in pin_ids):
        raise ValueError(f"robot {robot_name!r}: joints missing in the Pinocchio model")

    q_default = np.array(robot.per_joint(robot.default_joint_pos, "default_joint_pos"))
    lo = np.array([pm.lowerPositionLimit[pm.joints[j].idx_q] for j in pin_ids])
    hi = np.array([pm.upperPositionLimit[pm.joints[j].idx_q] for j in pin_ids])
    q_lower, q_upper = _leg_safe_box(robot, q_default, lo, hi)

    foot_frames, radii = [], []
    for fb in robot.foot_bodies:
        centre, radius = _foot_sphere(m, fb)
        bf = pm.getFrameId(fb)
        frame = pm.frames[bf]
        placement = frame.placement * pin.SE3(np.eye(3), centre)
        foot_frames.append(pm.addFrame(pin.Frame(fb + "_sphere", frame.parentJoint, bf, placement, pin.FrameType.OP_FRAME)))
        radii.append(radius)

    model = TrajoptModel(
        robot=robot, mj_model=m, pin_model=pm, mass=float(sum(i.mass for i in pm.inertias)),
        foot_radius=float(np.mean(radii)), q_default=q_default, q_lower=q_lower, q_upper=q_upper,
        qd_limit=np.array(robot.per_joint(robot.velocity_limit, "velocity_limit")),
        tau_limit=np.array(robot.per_joint(robot.torque_limit, "torque_limit")),
        base_height=float(robot.init_base_height), inertia_nominal=np.zeros((3, 3)), com_default=np.zeros(3),
        pin_joint_ids=pin_ids, foot_frame_ids=foot_frames,
    )
    data = pm.createData()
    q0 = model.pin_q(q_default)
    pin.ccrba(pm, data, q0, np.zeros(pm.nv))
    model.inertia_nominal = np.array(data.Ig.inertia)
    model.com_default = np.array(data.com[0])
    _build_casadi(model)
    return model


def _build_casadi(model: TrajoptModel) -> None:
    """CasADi forward kinematics of the base subtree from the Pinocchio model's parameters."""
    pm = model.pin_model
    q = ca.SX.sym("q", model.n_joints)
    col_of_joint = {jid: i for i, jid in enumerate(model.pin_joint_ids)}
    # Joint frames relative to the base (joint 1 = free flyer, identity at the base frame).
    rot = {1: ca.DM.eye(3)}
    pos = {1: ca.DM.zeros(3)}
    for jid in range(2, pm.njoints):
        parent = pm.parents[jid]
        place = pm.jointPlacements[jid]
        jm = pm.joints[jid]
        r_par = rot[parent] @ ca.DM(place.rotation)
        pos[jid] = pos[parent] + rot[parent] @ ca.DM(place.translation)
        axis = np.array(jm.extract().axis).ravel() if hasattr(jm.extract(), "axis") else None
        if axis is None:
            raise ValueError(f"joint {pm.names[jid]!r}: expected a revolute joint")
        rot[jid] = r_par @ _rotation(axis, q[col_of_joint[jid]])

    def frame_pos(fid):
        f = pm.frames[fid]
        return pos[f.parentJoint] + rot[f.parentJoint] @ ca.DM(f.placement.translation)

    feet = ca.horzcat(*[frame_pos(f) for f in model.foot_frame_ids])
    names = model.robot.joint_names
    knees = ca.horzcat(*[pos[model.pin_joint_ids[i]] for i, n in enumerate(names) if n.endswith("calf_joint")])
    hips = ca.horzcat(*[pos[model.pin_joint_ids[i]] for i, n in enumerate(names) if n.endswith("hip_joint")])
    total = 0
    for jid in range(1, pm.njoints):
        inert = pm.inertias[jid]
        total = total + inert.mass * (pos[jid] + rot[jid] @ ca.DM(inert.lever))
    com = total / model.mass
    jac_blocks = []
    for leg in range(4):
        jac_blocks.append(ca.jacobian(feet[:, leg], q[3 * leg: 3 * leg + 3]))
    model.feet_fn = ca.Function("feet", [q], [feet])
    model.knees_fn = ca.Function("knees", [q], [knees])
    model.hips_fn = ca.Function("hips", [q], [hips])
    model.com_fn = ca.Function("com", [q], [com])
    model.leg_jac_fn = ca.Function("leg_jac", [q], [ca.horzcat(*jac_blocks)])
    model.feet_jac_fn = ca.Function("feet_jac", [q], [feet, ca.horzcat(*jac_blocks)])
