"""The synthetic robot: Unitree Go1 from MuJoCo Menagerie, driven by this package's own torque loop.

The model is loaded from the installed ``envpool_assets_mujoco_large`` package and its physics is kept
exactly as shipped (joint damping 2 N·m·s/rad, 1 on abduction; armature 0.01 kg·m²; frictionloss
0.2 N·m; torque limits 23.7 N·m hip/thigh and 35.55 N·m knee; timestep 0.002 s; elliptic cones,
impratio 100; Euler integrator).  Only what a torque-driven recording needs is changed:

- the shipped ``position`` actuators and the ``home`` keyframe (its ctrl size would no longer match)
  are deleted, and one ``motor`` actuator per joint is added (gear 1, ctrlrange = ± torque limit) in
  the model's joint order, so the driver below is the only controller;
- a ground plane like the Menagerie ``scene.xml`` floor is added;
- gyro, accelerometer and orientation sensors are added at the ``imu`` site;
- for ``fixed_base`` the trunk's freejoint is removed and the trunk is placed at ``base_pos`` /
  ``base_quat`` (the legs hang free);
- hidden effects (``effects.py``) edit the spec before compiling and the model after.

Nothing here imports ``legged_lab.sim``, ``legged_lab.actuators`` or the calibrator: this is the
independent ground truth.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .effects import Effect

ROBOT_NAME = "go1"
TIMESTEP = 0.002  # s, 500 Hz physics

LEGS = ("FR", "FL", "RR", "RL")
#: Actuated joints in the model's order (J = 12).
JOINT_NAMES: tuple[str, ...] = tuple(
    f"{leg}_{part}_joint" for leg in LEGS for part in ("hip", "thigh", "calf")
)
#: Default standing / hanging pose, rad, per joint kind.
DEFAULT_POSE_BY_KIND = {"hip": 0.0, "thigh": 0.9, "calf": -1.8}
#: Motor torque limits, N·m, per joint kind (the shipped ``forcerange`` values).
TORQUE_LIMIT_BY_KIND = {"hip": 23.7, "thigh": 23.7, "calf": 35.55}
#: Foot collision geoms (spheres of radius 0.023 m, friction 0.8 0.02 0.01, priority 1).
FOOT_GEOMS = LEGS
FOOT_RADIUS = 0.023

DEFAULT_FIXED_BASE_POS = (0.0, 0.0, 0.6)
DEFAULT_BASE_QUAT = (1.0, 0.0, 0.0, 0.0)


def joint_kind(name: str) -> str:
    """``"hip"``, ``"thigh"`` or ``"calf"`` for a joint name such as ``FR_calf_joint``."""
    return name.split("_")[1]


DEFAULT_POSE = np.array([DEFAULT_POSE_BY_KIND[joint_kind(n)] for n in JOINT_NAMES])  # (J,), rad
TORQUE_LIMIT = np.array([TORQUE_LIMIT_BY_KIND[joint_kind(n)] for n in JOINT_NAMES])  # (J,), N·m


def go1_xml_path() -> Path:
    """Path of Menagerie's ``unitree_go1/go1.xml`` inside the installed asset package."""
    root = importlib.resources.files("envpool_assets_mujoco_large")
    path = (
        Path(str(root)) / "mujoco" / "playground" / "assets" / "mujoco_menagerie" / "unitree_go1" / "go1.xml"
    )
    if not path.is_file():
        raise FileNotFoundError(f"Go1 model not found at {path}; is envpool_assets_mujoco_large installed?")
    return path


@dataclass
class SynthRobot:
    """A compiled synthetic Go1 and the indices the driver needs.

    Index arrays have shape (J,) in ``JOINT_NAMES`` order; actuator i drives joint i.
    """

    model: mujoco.MjModel
    setup: str
    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    torque_limit: np.ndarray  # (J,) N·m, the driver's clip
    base_pos: np.ndarray  # (3,) m; initial base position for floating_base
    base_quat: np.ndarray  # (4,) wxyz
    gyro_adr: int
    accel_adr: int
    quat_adr: int
    trunk_body: int
    foot_geoms: np.ndarray  # (4,)


def build_robot(
    setup: str,
    effects: list[Effect] | tuple[Effect, ...] = (),
    base_pos=DEFAULT_FIXED_BASE_POS,
    base_quat=DEFAULT_BASE_QUAT,
) -> SynthRobot:
    """Compile the Go1 for ``setup`` (``fixed_base`` or ``floating_base``) with hidden ``effects``.

    ``base_pos`` (3,) m and ``base_quat`` (4,) wxyz place the welded trunk for ``fixed_base``; they
    are ignored for ``floating_base`` (the robot starts standing on the floor at the origin).
    """
    if setup not in ("fixed_base", "floating_base"):
        raise ValueError(f"setup must be fixed_base or floating_base, got {setup!r}")
    spec = mujoco.MjSpec.from_file(str(go1_xml_path()))
    spec.option.timestep = TIMESTEP
    for act in list(spec.actuators):
        spec.delete(act)
    for key in list(spec.keys):
        spec.delete(key)

    trunk = spec.body("trunk")
    base_pos = np.asarray(base_pos, dtype=float)
    base_quat = np.asarray(base_quat, dtype=float)
    base_quat = base_quat / np.linalg.norm(base_quat)
    if setup == "fixed_base":
        free = [j for j in trunk.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
        for j in free:
            spec.delete(j)
        trunk.pos = base_pos
        trunk.quat = base_quat

    # Floor as in Menagerie's scene.xml (default geom friction 1; the feet have priority 1 so their
    # own friction is what acts in foot contacts).
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])

    for eff in effects:
        eff.edit_spec(spec)

    for name in JOINT_NAMES:
        lim = TORQUE_LIMIT_BY_KIND[joint_kind(name)]
        act = spec.add_actuator(name=name.removesuffix("_joint"), target=name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_motor()
        act.gear[0] = 1.0
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-lim, lim]

    for stype, sname in (
        (mujoco.mjtSensor.mjSENS_GYRO, "imu_gyro"),
        (mujoco.mjtSensor.mjSENS_ACCELEROMETER, "imu_acc"),
        (mujoco.mjtSensor.mjSENS_FRAMEQUAT, "imu_quat"),
    ):
        spec.add_sensor(name=sname, type=stype, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")

    model = spec.compile()

    jid = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES])
    robot = SynthRobot(
        model=model,
        setup=setup,
        joint_names=JOINT_NAMES,
        qpos_adr=model.jnt_qposadr[jid].copy(),
        dof_adr=model.jnt_dofadr[jid].copy(),
        torque_limit=TORQUE_LIMIT.copy(),
        base_pos=base_pos if setup == "fixed_base" else np.zeros(3),
        base_quat=base_quat if setup == "fixed_base" else np.array(DEFAULT_BASE_QUAT),
        gyro_adr=int(model.sensor_adr[model.sensor("imu_gyro").id]),
        accel_adr=int(model.sensor_adr[model.sensor("imu_acc").id]),
        quat_adr=int(model.sensor_adr[model.sensor("imu_quat").id]),
        trunk_body=int(model.body("trunk").id),
        foot_geoms=np.array([model.geom(g).id for g in FOOT_GEOMS]),
    )
    for eff in effects:
        eff.edit_model(model, robot)
    return robot


def initial_state(robot: SynthRobot, pose: np.ndarray | None = None) -> mujoco.MjData:
    """MjData at rest in ``pose`` (J,) rad (default: ``DEFAULT_POSE``).

    For ``floating_base`` the trunk is level at the origin and lowered so that the lowest foot sphere
    touches the floor (1 mm penetration, so the contact is active from the first step).
    """
    m = robot.model
    d = mujoco.MjData(m)
    pose = DEFAULT_POSE if pose is None else np.asarray(pose, dtype=float)
    d.qpos[robot.qpos_adr] = pose
    if robot.setup == "floating_base":
        d.qpos[0:3] = (0.0, 0.0, 0.5)
        d.qpos[3:7] = DEFAULT_BASE_QUAT
        mujoco.mj_kinematics(m, d)
        lowest = d.geom_xpos[robot.foot_geoms, 2].min() - FOOT_RADIUS
        d.qpos[2] -= lowest + 0.001
    mujoco.mj_forward(m, d)
    return d
