"""Single-rigid-body (centroidal) model of a quadruped for convex MPC.

State (13): roll-pitch-yaw Θ, COM position p (world), angular velocity ω (world), COM velocity v
(world), and a constant 1 scaled gravity state (x[12] = -g enters the v_z row), the formulation of
Di Carlo et al., "Dynamic Locomotion in the MIT Cheetah 3 Through Convex Model-Predictive Control",
IROS 2018. Inputs (12): ground reaction forces on the robot at the four feet (world frame), leg
order FR, FL, RR, RL.

    dΘ/dt = Rz(ψ)ᵀ ω              (small roll/pitch)
    dp/dt = v
    dω/dt = I_w⁻¹ Σ r_i × f_i       I_w = R I_b Rᵀ, the body inertia in the world frame
    dv/dt = Σ f_i / m + g

discretized by the exact zero-order-hold matrix exponential over one MPC step.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import scipy.linalg

GRAVITY = 9.81
NX = 13
NU = 12


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (roll, pitch, yaw) of a w x y z unit quaternion."""
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


@dataclass
class RigidBody:
    mass: float
    """Total robot mass, kg."""
    inertia_body: np.ndarray
    """(3, 3) composite inertia about the COM in the base frame, kg·m²."""


def composite_rigid_body(model: mujoco.MjModel, qpos: np.ndarray, base_body: str) -> RigidBody:
    """Whole-robot mass and composite inertia about the COM, in the base frame, at ``qpos``
    (the default standing pose: the legs are lumped into the trunk, as the SRBD model assumes)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    masses = model.body_mass[1:]
    pos = data.xipos[1:]
    com = (masses[:, None] * pos).sum(0) / masses.sum()
    inertia = np.zeros((3, 3))
    for b in range(1, model.nbody):
        r = data.ximat[b].reshape(3, 3)
        i_b = r @ np.diag(model.body_inertia[b]) @ r.T
        d = data.xipos[b] - com
        inertia += i_b + model.body_mass[b] * (d @ d * np.eye(3) - np.outer(d, d))
    r_base = data.xmat[model.body(base_body).id].reshape(3, 3)
    return RigidBody(mass=float(masses.sum()), inertia_body=r_base.T @ inertia @ r_base)


def continuous_dynamics(body: RigidBody, rot: np.ndarray, yaw: float, feet_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A (13,13), B (13,12)) of the model at body orientation ``rot`` (3,3) and yaw, with foot
    positions relative to the COM ``feet_rel`` (4, 3), world frame."""
    a = np.zeros((NX, NX))
    a[0:3, 6:9] = rot_z(yaw).T
    a[3:6, 9:12] = np.eye(3)
    a[11, 12] = 1.0  # x[12] = -g
    i_world_inv = np.linalg.inv(rot @ body.inertia_body @ rot.T)
    b = np.zeros((NX, NU))
    for leg in range(4):
        b[6:9, 3 * leg : 3 * leg + 3] = i_world_inv @ skew(feet_rel[leg])
        b[9:12, 3 * leg : 3 * leg + 3] = np.eye(3) / body.mass
    return a, b


def discretize(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization."""
    m = np.zeros((NX + NU, NX + NU))
    m[:NX, :NX] = a
    m[:NX, NX:] = b
    e = scipy.linalg.expm(m * dt)
    return e[:NX, :NX], e[:NX, NX:]
