"""Scene building with MjSpec: the robot, driven by torque motors, on a ground.

The robot's own actuators are replaced by one ``motor`` actuator per joint in the config's
joint order (ctrl = joint torque, N·m), so that the actuator models in ``legged_lab.actuators``
decide the torque. That is what lets training and calibration share one actuator
implementation; MuJoCo position actuators would hide the PD law inside the solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from legged_lab.config import ConfigError
from legged_lab.robots import RobotCfg

IMU_GYRO = "imu_gyro"
IMU_ACC = "imu_acc"
IMU_QUAT = "imu_quat"


@dataclass
class TerrainCfg:
    type: str = "plane"
    """Only "plane" for now; heightfields and meshes plug in here."""
    friction: float = 1.0
    """Sliding friction of the ground; MuJoCo combines it with each geom's by the max rule."""
    size: float = 0.0
    """Half extent of the plane, m; 0 means infinite."""


@dataclass
class SceneCfg:
    timestep: float = 0.002
    """Physics step, s."""
    solver_iterations: int | None = None
    """Most constraint-solver iterations per physics step; None keeps the robot model's own (MuJoCo's
    default, 100, for the Menagerie models). MuJoCo Warp iterates every world until the last one
    converges, so one hard world sets the cost of the whole batch: a step costs the largest iteration
    count over the worlds, not their mean."""
    solver_ls_iterations: int | None = None
    """Most line-search iterations per solver iteration; None keeps the model's own (50)."""
    fixed_base: bool = False
    """Weld the base in place (robot on a stand) instead of a free joint."""
    base_pos: tuple[float, float, float] | None = None
    """World position of the base, m; None means (0, 0, init_base_height)."""
    base_quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """World orientation of the base, w x y z."""
    imu_sensors: bool = False
    """Add gyro, accelerometer and orientation sensors at the IMU site (the accelerometer costs an
    extra pass in the solver, so training leaves them off and computes base state from qpos/qvel)."""
    render_size: tuple[int, int] = (640, 480)
    """Offscreen framebuffer, pixels."""


def build_spec(robot: RobotCfg, scene: SceneCfg | None = None, terrain: TerrainCfg | None = None) -> mujoco.MjSpec:
    """The MjSpec of the robot in its scene; see the module docstring for what changes."""
    scene = scene or SceneCfg()
    terrain = terrain or TerrainCfg()
    spec = robot.load_spec()
    spec.option.timestep = scene.timestep
    if scene.solver_iterations is not None:
        spec.option.iterations = scene.solver_iterations
    if scene.solver_ls_iterations is not None:
        spec.option.ls_iterations = scene.solver_ls_iterations

    # Actuators, keyframes and sensors of the source model refer to its own control layout;
    # ours replaces all three.
    for element in list(spec.actuators) + list(spec.keys) + list(spec.sensors):
        spec.delete(element)

    _check_names(spec, robot)
    base = spec.body(robot.base_body)
    base_pos = scene.base_pos if scene.base_pos is not None else (0.0, 0.0, robot.init_base_height)
    base.pos = np.asarray(base_pos, dtype=float)
    base.quat = np.asarray(scene.base_quat, dtype=float)
    if scene.fixed_base:
        for joint in list(base.joints):
            if joint.type == mujoco.mjtJoint.mjJNT_FREE:
                spec.delete(joint)

    torque_limit = robot.per_joint(robot.torque_limit, "torque_limit")
    for name, limit in zip(robot.joint_names, torque_limit):
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = np.array([-limit, limit])

    _add_ground(spec, terrain)
    _add_lights_and_camera(spec, robot)
    if scene.imu_sensors:
        _add_imu(spec, robot)
    spec.visual.global_.offwidth = scene.render_size[0]
    spec.visual.global_.offheight = scene.render_size[1]

    if robot.calibration:
        from legged_lab.calibration import apply_model_effects, load_calibration

        apply_model_effects(spec, robot, load_calibration(robot.calibration, robot))
    return spec


def _check_names(spec: mujoco.MjSpec, robot: RobotCfg) -> None:
    """Every body and joint the robot config names is in its model, or a ``ConfigError`` that says
    which field, which name and what the model has (rather than MuJoCo's KeyError at first use)."""
    found = {"body": [b.name for b in spec.bodies if b.name], "joint": [j.name for j in spec.joints if j.name]}
    fields = {"base_body": ("body", [robot.base_body]), "foot_bodies": ("body", robot.foot_bodies),
              "allowed_contact_bodies": ("body", robot.allowed_contact_bodies), "joint_names": ("joint", robot.joint_names)}
    for field_name, (kind, names) in fields.items():
        missing = [n for n in names if n not in found[kind]]
        if missing:
            plural = {"body": "bodies", "joint": "joints"}[kind]
            raise ConfigError(f"env.robot.{field_name}: {', '.join(map(repr, missing))} not among the {plural} of "
                              f"{robot.model_file or robot.name}, which are {found[kind]}")


def build_model(robot: RobotCfg, scene: SceneCfg | None = None, terrain: TerrainCfg | None = None) -> mujoco.MjModel:
    spec = build_spec(robot, scene, terrain)
    try:
        return spec.compile()
    except ValueError as e:
        raise ValueError(f"robot {robot.name!r}: model {robot.model_path()} does not compile: {e}") from e


def default_qpos(model: mujoco.MjModel, robot: RobotCfg, base_pos=None) -> np.ndarray:
    """(nq,) qpos of the default standing pose: base at its init height, joints at default_joint_pos."""
    qpos = model.qpos0.copy()
    for name, value in zip(robot.joint_names, robot.per_joint(robot.default_joint_pos, "default_joint_pos")):
        qpos[model.jnt_qposadr[model.joint(name).id]] = value
    base_id = model.body(robot.base_body).id
    if model.body_jntnum[base_id] and model.jnt_type[model.body_jntadr[base_id]] == mujoco.mjtJoint.mjJNT_FREE:
        adr = model.jnt_qposadr[model.body_jntadr[base_id]]
        qpos[adr : adr + 3] = base_pos if base_pos is not None else (0.0, 0.0, robot.init_base_height)
        qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
    return qpos


def joint_indices(model: mujoco.MjModel, joint_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """qpos and qvel addresses of the named hinge joints, in the given order; each (num_joints,)."""
    ids = [model.joint(n).id for n in joint_names]
    return np.array([model.jnt_qposadr[i] for i in ids]), np.array([model.jnt_dofadr[i] for i in ids])


def _add_ground(spec: mujoco.MjSpec, terrain: TerrainCfg) -> None:
    if terrain.type != "plane":
        raise ValueError(f"terrain.type: expected 'plane', got {terrain.type!r}")
    tex = spec.add_texture(
        name="ground_checker", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        width=300, height=300, rgb1=[0.2, 0.3, 0.4], rgb2=[0.1, 0.2, 0.3],
    )
    mat = spec.add_material(name="ground_material", texrepeat=[5, 5], reflectance=0.1)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    spec.worldbody.add_geom(
        name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[terrain.size, terrain.size, 0.05],
        material="ground_material", friction=[terrain.friction, 0.005, 0.0001], condim=3,
    )


def _add_lights_and_camera(spec: mujoco.MjSpec, robot: RobotCfg) -> None:
    spec.worldbody.add_light(name="sun", pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.6, 0.6, 0.6])
    base = spec.body(robot.base_body)
    if not any(c.name == "track" for c in spec.cameras):
        base.add_camera(name="track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, pos=[0, -2.0, 0.8],
                        xyaxes=[1, 0, 0, 0, 0.4, 1])


def _add_imu(spec: mujoco.MjSpec, robot: RobotCfg) -> None:
    site_name = robot.imu_site
    if site_name is None or spec.site(site_name) is None:
        site_name = "legged_lab_imu"
        spec.body(robot.base_body).add_site(name=site_name)
    for name, kind in ((IMU_GYRO, mujoco.mjtSensor.mjSENS_GYRO), (IMU_ACC, mujoco.mjtSensor.mjSENS_ACCELEROMETER),
                       (IMU_QUAT, mujoco.mjtSensor.mjSENS_FRAMEQUAT)):
        spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site_name)
