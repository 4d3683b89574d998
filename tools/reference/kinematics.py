"""Robot state read from MuJoCo: base, COM, joints, feet and the feet's leg Jacobians.

One robot model for physics and control: foot positions, velocities and Jacobians come from the
same MjModel that ``legged_lab.sim.scene.build_model`` gives training (``mj_jac`` at the foot
sphere's centre), so no second (Pinocchio) model can disagree with the physics.
Leg order FR, FL, RR, RL; joints in the robot config's order (leg-major, hip/thigh/calf).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from legged_lab.robots import RobotCfg
from legged_lab.sim.scene import joint_indices

from .srbd import quat_to_rpy


@dataclass
class RobotState:
    base_pos: np.ndarray  # (3,) world
    base_quat: np.ndarray  # (4,) w x y z
    base_rot: np.ndarray  # (3, 3) body -> world
    base_rpy: np.ndarray  # (3,)
    base_lin_vel_w: np.ndarray  # (3,) world
    base_lin_vel_b: np.ndarray  # (3,) body frame
    base_ang_vel_w: np.ndarray  # (3,) world
    base_ang_vel_b: np.ndarray  # (3,) body frame
    com_pos: np.ndarray  # (3,) whole-robot COM, world
    com_vel: np.ndarray  # (3,) whole-robot COM velocity, world
    joint_pos: np.ndarray  # (12,)
    joint_vel: np.ndarray  # (12,)
    foot_pos: np.ndarray  # (4, 3) foot sphere centres, world
    foot_vel: np.ndarray  # (4, 3) world
    foot_jac: np.ndarray  # (4, 3, 12) d foot_pos / d joint_pos (world frame, joint columns)
    foot_contact: np.ndarray  # (4,) bool, foot geom touching the ground
    bias: np.ndarray  # (12,) qfrc_bias at the joints (gravity, Coriolis)
    passive: np.ndarray  # (12,) qfrc_passive at the joints (the model's joint damping)


class Kinematics:
    def __init__(self, model: mujoco.MjModel, robot: RobotCfg):
        self.model = model
        self.robot = robot
        self.qpos_idx, self.qvel_idx = joint_indices(model, robot.joint_names)
        self.base_id = model.body(robot.base_body).id
        base_joint = model.body_jntadr[self.base_id]
        if model.jnt_type[base_joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"robot {robot.name!r}: the reference controller needs a floating base")
        self.base_qpos = model.jnt_qposadr[base_joint]
        self.base_qvel = model.jnt_dofadr[base_joint]
        self.foot_geoms = []
        for name in robot.foot_bodies:
            b = model.body(name).id
            spheres = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
            if len(spheres) != 1:
                raise ValueError(f"robot {robot.name!r}: expected one foot sphere on {name!r}, found {len(spheres)}")
            self.foot_geoms.append(spheres[0])
        self.foot_bodies = [model.body(n).id for n in robot.foot_bodies]
        self.foot_radius = float(np.mean([model.geom_size[g][0] for g in self.foot_geoms]))
        self.ground_geom = model.geom("ground").id
        self._jacp = np.zeros((3, model.nv))

    def read(self, data: mujoco.MjData) -> RobotState:
        """State of ``data`` (positions and velocities must be forwarded, as after mj_step or
        mj_forward)."""
        m = self.model
        mujoco.mj_subtreeVel(m, data)
        q = data.qpos[self.base_qpos : self.base_qpos + 7]
        rot = data.xmat[self.base_id].reshape(3, 3).copy()
        v_w = data.qvel[self.base_qvel : self.base_qvel + 3].copy()
        w_b = data.qvel[self.base_qvel + 3 : self.base_qvel + 6].copy()
        foot_pos = np.zeros((4, 3))
        jac = np.zeros((4, 3, 12))
        foot_vel = np.zeros((4, 3))
        for i, g in enumerate(self.foot_geoms):
            foot_pos[i] = data.geom_xpos[g]
            mujoco.mj_jac(m, data, self._jacp, None, foot_pos[i], self.foot_bodies[i])
            foot_vel[i] = self._jacp @ data.qvel
            jac[i] = self._jacp[:, self.qvel_idx]
        contact = np.zeros(4, dtype=bool)
        for c in data.contact[: data.ncon]:
            for i, g in enumerate(self.foot_geoms):
                if (c.geom1 == g and c.geom2 == self.ground_geom) or (c.geom2 == g and c.geom1 == self.ground_geom):
                    contact[i] = True
        return RobotState(
            base_pos=q[:3].copy(), base_quat=q[3:7].copy(), base_rot=rot, base_rpy=quat_to_rpy(q[3:7]),
            base_lin_vel_w=v_w, base_lin_vel_b=rot.T @ v_w, base_ang_vel_w=rot @ w_b, base_ang_vel_b=w_b,
            com_pos=data.subtree_com[self.base_id].copy(), com_vel=data.subtree_linvel[self.base_id].copy(),
            joint_pos=data.qpos[self.qpos_idx].copy(), joint_vel=data.qvel[self.qvel_idx].copy(),
            foot_pos=foot_pos, foot_vel=foot_vel, foot_jac=jac, foot_contact=contact,
            bias=data.qfrc_bias[self.qvel_idx].copy(), passive=data.qfrc_passive[self.qvel_idx].copy(),
        )

    def body_contacts(self, data: mujoco.MjData, allowed: set[int]) -> bool:
        """Whether any body outside ``allowed`` (body ids) touches the ground."""
        for c in data.contact[: data.ncon]:
            if c.geom1 == self.ground_geom:
                other = c.geom2
            elif c.geom2 == self.ground_geom:
                other = c.geom1
            else:
                continue
            if self.model.geom_bodyid[other] not in allowed:
                return True
        return False
