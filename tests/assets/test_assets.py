"""Robot configs in ``assets/``: they load, agree with their models, keep or correct the physics as
documented, and stand in their default pose under their own PD (plain CPU MuJoCo)."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import mujoco
import numpy as np
import pytest

import assets
from legged_lab.robots import RobotCfg, get_robot, register_robot, robot_names
from legged_lab.sim.scene import build_model

ROBOT_NAMES = sorted(assets.ROBOTS)
PER_JOINT_FIELDS = ("default_joint_pos", "kp", "kd", "torque_limit", "velocity_limit")
STAND_TIME = 2.0  # s


@pytest.fixture(scope="module")
def built() -> dict[str, tuple[RobotCfg, mujoco.MjModel]]:
    """Each robot's config and its scene model (torque motors, ground), built once."""
    out = {}
    for name in ROBOT_NAMES:
        robot = get_robot(name)
        out[name] = (robot, build_model(robot))
    return out


def raw_model(robot: RobotCfg) -> mujoco.MjModel:
    """The model file exactly as shipped (no spec_edit, no scene)."""
    return mujoco.MjModel.from_xml_path(str(robot.model_path()))


def set_default_state(
    model: mujoco.MjModel, data: mujoco.MjData, robot: RobotCfg, base_z: float
) -> np.ndarray:
    """Default joint pose, base upright at (0, 0, base_z), at rest; returns the (num_joints,) pose."""
    mujoco.mj_resetData(model, data)
    q0 = np.array(robot.per_joint(robot.default_joint_pos, "default_joint_pos"))
    for name, value in zip(robot.joint_names, q0):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    free = model.jnt_qposadr[model.body_jntadr[model.body(robot.base_body).id]]
    data.qpos[free : free + 7] = (0.0, 0.0, base_z, 1.0, 0.0, 0.0, 0.0)
    return q0


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> float:
    """World z of the lowest point of a sphere, capsule or mesh geom, m."""
    kind = model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return data.geom_xpos[geom][2] - model.geom_size[geom][0]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axis_z = data.geom_xmat[geom].reshape(3, 3)[2, 2]
        return data.geom_xpos[geom][2] - abs(axis_z) * model.geom_size[geom][1] - model.geom_size[geom][0]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        verts = model.mesh_vert[
            model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]
        ]
        return float((data.geom_xpos[geom] + verts @ data.geom_xmat[geom].reshape(3, 3).T)[:, 2].min())
    return data.geom_xpos[geom][2] - model.geom_rbound[geom]  # boxes, cylinders: bounding sphere


def roll_pitch(quat: np.ndarray) -> tuple[float, float]:
    w, x, y, z = quat
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return roll, pitch


# -- registry ---------------------------------------------------------------------------------


def test_registry_gives_fresh_configs():
    assert ROBOT_NAMES == ["g1", "go1", "mini_cheetah", "spot"]
    assert robot_names() == ROBOT_NAMES
    for name in ROBOT_NAMES:
        a, b = get_robot(name), get_robot(name)
        assert isinstance(a, RobotCfg) and a.name == name
        assert a is not b and a.kp is not b.kp and a.joint_names is not b.joint_names
        a.kp[".*"] = -1.0
        a.joint_names.append("nope")
        assert get_robot(name).kp == b.kp and get_robot(name).joint_names == b.joint_names


def test_the_core_finds_the_robots_through_the_entry_point():
    """A fresh interpreter that imports only legged_lab finds assets' robots: pyproject names
    ``assets`` in the ``legged_lab.robots`` group, and the core never imports it by name."""
    code = ("import sys; from legged_lab.robots import robot_names; assert 'assets' not in sys.modules; "
            "print(robot_names()); assert 'assets' in sys.modules")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(ROBOT_NAMES)


def test_registering_a_name_twice_is_refused():
    register_robot("go1", assets.ROBOTS["go1"])  # the same factory again is fine
    with pytest.raises(ValueError, match="registered twice"):
        register_robot("go1", assets.ROBOTS["spot"])


def test_unknown_robot_lists_valid_names():
    with pytest.raises(KeyError) as err:
        get_robot("anymal")
    assert "anymal" in str(err.value) and all(name in str(err.value) for name in ROBOT_NAMES)


# -- every config against its model -----------------------------------------------------------


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_config_matches_model(name, built):
    robot, model = built[name]
    assert robot.model_path().is_file()
    if robot.license_file:
        assert robot.license_path().is_file()

    # joints: unique, present, hinges; the scene's motors follow joint_names in order
    assert len(set(robot.joint_names)) == len(robot.joint_names)
    assert model.nu == len(robot.joint_names)
    for i, joint_name in enumerate(robot.joint_names):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint_name)
        assert jid >= 0, f"{name}: joint {joint_name!r} not in the model"
        assert model.jnt_type[jid] == mujoco.mjtJoint.mjJNT_HINGE, f"{name}: {joint_name} is not a hinge"
        assert model.actuator_trnid[i, 0] == jid

    values = {f: np.array(robot.per_joint(getattr(robot, f), f)) for f in PER_JOINT_FIELDS}
    for field, v in values.items():
        assert v.shape == (len(robot.joint_names),) and np.all(np.isfinite(v)), field
    for field in ("kp", "kd", "torque_limit", "velocity_limit"):
        assert np.all(values[field] > 0), f"{name}: {field} must be positive"
    np.testing.assert_allclose(model.actuator_ctrlrange[:, 1], values["torque_limit"])

    # default pose inside the joint ranges (unlimited joints pass)
    for joint_name, q in zip(robot.joint_names, values["default_joint_pos"]):
        jid = model.joint(joint_name).id
        if model.jnt_limited[jid]:
            lo, hi = model.jnt_range[jid]
            assert lo <= q <= hi, f"{name}: default {joint_name} = {q} outside [{lo}, {hi}]"

    # bodies and sites
    body_names = {model.body(i).name for i in range(model.nbody)}
    for body in [robot.base_body, *robot.foot_bodies, *robot.allowed_contact_bodies]:
        assert body in body_names, f"{name}: body {body!r} not in the model"
    assert set(robot.foot_bodies) <= set(robot.allowed_contact_bodies)
    base = model.body(robot.base_body).id
    assert (
        model.body_jntnum[base] == 1 and model.jnt_type[model.body_jntadr[base]] == mujoco.mjtJoint.mjJNT_FREE
    )
    if robot.imu_site is not None:
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, robot.imu_site) >= 0
    # every foot body carries a contact-capable geom
    for body in robot.foot_bodies:
        bid = model.body(body).id
        assert any(
            model.geom_bodyid[g] == bid and (model.geom_contype[g] or model.geom_conaffinity[g])
            for g in range(model.ngeom)
        ), f"{name}: foot {body} has no collision geom"

    assert robot.nconmax > 0 and robot.njmax > 0 and 0 < robot.action_scale <= 1.0
    for key in (
        "model",
        "default_joint_pos",
        "init_base_height",
        "kp/kd",
        "torque_limit",
        "velocity_limit",
        "nconmax/njmax",
    ):
        assert robot.sources.get(key), f"{name}: sources[{key!r}] missing"


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_feet_just_touch_at_init_height(name, built):
    """At init_base_height the default pose's lowest collision point is on a foot, 0-1 mm above ground."""
    robot, model = built[name]
    data = mujoco.MjData(model)
    set_default_state(model, data, robot, robot.init_base_height)
    mujoco.mj_kinematics(model, data)
    ground = model.geom("ground").id
    lowest = min(
        (lowest_point(model, data, g), model.body(model.geom_bodyid[g]).name)
        for g in range(model.ngeom)
        if g != ground and (model.geom_contype[g] or model.geom_conaffinity[g])
    )
    assert 0.0 <= lowest[0] <= 1e-3, f"{name}: lowest point {lowest[0] * 1e3:.2f} mm above ground"
    assert lowest[1] in robot.foot_bodies


# -- physics kept or corrected ------------------------------------------------------------------


def test_go1_physics_as_shipped(built):
    robot, model = built["go1"]
    assert robot.spec_edit is None
    shipped = raw_model(robot)
    for i in range(shipped.nbody):  # masses and inertias identical to the file's
        b = model.body(shipped.body(i).name).id
        assert model.body_mass[b] == shipped.body_mass[i]
        np.testing.assert_array_equal(model.body_inertia[b], shipped.body_inertia[i])
    assert model.body("trunk").mass[0] == pytest.approx(5.204)
    torque = robot.per_joint(robot.torque_limit, "torque_limit")
    for joint_name, limit in zip(robot.joint_names, torque):
        dof = model.jnt_dofadr[model.joint(joint_name).id]
        assert model.dof_damping[dof] == (1.0 if joint_name.endswith("_hip_joint") else 2.0)
        assert model.dof_armature[dof] == pytest.approx(0.01)
        assert model.dof_frictionloss[dof] == pytest.approx(0.2)
        assert limit == (35.55 if joint_name.endswith("_calf_joint") else 23.7)
        # the file's own actuator on this joint has the same force range
        act = next(
            a for a in range(shipped.nu) if shipped.actuator_trnid[a, 0] == shipped.joint(joint_name).id
        )
        assert shipped.actuator_forcerange[act, 1] == pytest.approx(limit)


def test_mini_cheetah_corrected_to_published_robot(built):
    robot, model = built["mini_cheetah"]
    shipped = raw_model(robot)
    before, after = float(shipped.body_mass.sum()), float(model.body_mass.sum())
    print(f"mini_cheetah total mass: {before:.3f} kg as shipped -> {after:.3f} kg corrected")
    assert before == pytest.approx(12.473, abs=1e-3)  # the file's trunk is the Go2 base (6.921 kg)
    assert after == pytest.approx(9.0, abs=0.5)
    trunk = model.body("base").id
    assert np.all(model.body_inertia[trunk] > 0)
    assert model.body_mass[trunk] < shipped.body_mass[shipped.body("base").id]
    torque = dict(zip(robot.joint_names, robot.per_joint(robot.torque_limit, "torque_limit")))
    for joint_name, limit in torque.items():
        assert limit == (26.0 if joint_name.endswith("_calf_joint") else 17.0)
    for leg in ("FR", "FL", "RR", "RL"):
        hip = model.joint(f"{leg}_hip_joint").id
        assert model.jnt_limited[hip] and np.allclose(model.jnt_range[hip], (-1.5, 1.5))
    # the trunk mesh now collides (with the ground; not with the thighs inside it)
    assert any(model.geom_bodyid[g] == trunk and model.geom_contype[g] for g in range(model.ngeom))


def test_spot_and_g1_physics_as_shipped(built):
    for name in ("spot", "g1"):
        robot, model = built[name]
        assert robot.spec_edit is None
        shipped = raw_model(robot)
        assert float(model.body_mass.sum()) == pytest.approx(float(shipped.body_mass.sum()))
    robot, model = built["g1"]
    for joint_name, limit in zip(robot.joint_names, robot.per_joint(robot.torque_limit, "torque_limit")):
        jid = model.joint(joint_name).id  # G1's limits are the file's joint actuatorfrcrange
        assert model.jnt_actfrclimited[jid] and model.jnt_actfrcrange[jid, 1] == pytest.approx(limit)


# -- standing under PD --------------------------------------------------------------------------


def simulate(robot: RobotCfg, model: mujoco.MjModel, mode: str) -> dict:
    """2 s of plain MuJoCo. mode "stand": PD to the default pose from init_base_height; "collapse":
    zero torque from the same start; "drop": zero torque, dropped 0.3 m tilted (roll 1.2, pitch 0.6 rad)."""
    data = mujoco.MjData(model)
    q0 = set_default_state(model, data, robot, robot.init_base_height + (0.3 if mode == "drop" else 0.0))
    if mode == "drop":
        free = model.jnt_qposadr[model.body_jntadr[model.body(robot.base_body).id]]
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array([1.2, 0.6, 0.0]), "xyz")
        data.qpos[free + 3 : free + 7] = quat
    qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names])
    vadr = np.array([model.jnt_dofadr[model.joint(n).id] for n in robot.joint_names])
    kp = np.array(robot.per_joint(robot.kp, "kp"))
    kd = np.array(robot.per_joint(robot.kd, "kd"))
    limit = np.array(robot.per_joint(robot.torque_limit, "torque_limit"))
    base = model.body(robot.base_body).id
    mujoco.mj_forward(model, data)
    z0 = data.xpos[base][2]
    out = dict(z0=z0, z_min=z0, z_max=z0, tilt=0.0, joint_dev=0.0, ncon=0, nefc=0)
    for _ in range(round(STAND_TIME / model.opt.timestep)):
        if mode == "stand":
            q, qd = data.qpos[qadr], data.qvel[vadr]
            data.ctrl[:] = np.clip(kp * (q0 - q) - kd * qd, -limit, limit)
        mujoco.mj_step(model, data)
        z = data.xpos[base][2]
        out["z_min"], out["z_max"] = min(out["z_min"], z), max(out["z_max"], z)
        out["tilt"] = max(out["tilt"], *map(abs, roll_pitch(data.xquat[base])))
        out["joint_dev"] = max(out["joint_dev"], float(np.abs(data.qpos[qadr] - q0).max()))
        out["ncon"], out["nefc"] = max(out["ncon"], data.ncon), max(out["nefc"], data.nefc)
    out["finite"] = bool(np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)))
    out["xy_drift"] = float(np.linalg.norm(data.xpos[base][:2]))
    out["base_speed"] = float(np.linalg.norm(data.qvel[:3]))
    return out


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_stands_in_default_pose_under_pd(name, built):
    robot, model = built[name]
    r = simulate(robot, model, "stand")
    print(
        f"{name}: base {r['z0']:.3f} m -> min {r['z_min']:.3f} m, tilt {r['tilt']:.3f} rad, "
        f"joint dev {r['joint_dev']:.3f} rad, contacts {r['ncon']}, rows {r['nefc']}"
    )
    assert r["finite"]
    assert r["z_min"] > 0.7 * r["z0"], f"{name}: sank/fell to {r['z_min']:.3f} m from {r['z0']:.3f} m"
    assert r["z_max"] < r["z0"] + 0.02, f"{name}: base rose to {r['z_max']:.3f} m"
    assert r["tilt"] < 0.15, f"{name}: roll/pitch reached {r['tilt']:.3f} rad"
    assert r["joint_dev"] < 0.45, f"{name}: a joint left the default pose by {r['joint_dev']:.3f} rad"
    assert r["xy_drift"] < 0.1 and r["base_speed"] < 0.1, f"{name}: still moving after {STAND_TIME} s"
    assert r["ncon"] <= robot.nconmax and r["nefc"] <= robot.njmax


@pytest.mark.parametrize("name", ROBOT_NAMES)
@pytest.mark.parametrize("mode", ["collapse", "drop"])
def test_contact_budget_holds_in_a_fall(name, mode, built):
    """nconmax/njmax keep their headroom over what a limp collapse and a tilted drop produce."""
    robot, model = built[name]
    r = simulate(robot, model, mode)
    assert r["finite"]
    assert r["z_min"] < 0.8 * robot.init_base_height  # it did fall
    assert 1.5 * r["ncon"] <= robot.nconmax, f"{name}: {r['ncon']} contacts vs nconmax {robot.nconmax}"
    assert 1.5 * r["nefc"] <= robot.njmax, f"{name}: {r['nefc']} rows vs njmax {robot.njmax}"


def test_every_pattern_matches_a_joint():
    """Each pattern of a per-joint dict fully matches at least one joint (no dead or misspelt entries)."""
    for name in ROBOT_NAMES:
        robot = get_robot(name)
        for field in PER_JOINT_FIELDS:
            for pattern in getattr(robot, field):
                re.compile(pattern)
                assert any(re.fullmatch(pattern, j) for j in robot.joint_names), (
                    f"{name}.{field}: {pattern!r} matches nothing"
                )


def test_scene_solver_limits_reach_the_model_or_keep_its_own(built):
    from legged_lab.sim.scene import SceneCfg

    robot, model = built["go1"]
    assert (model.opt.iterations, model.opt.ls_iterations) == (100, 50)  # the model's own, kept by default
    capped = build_model(robot, SceneCfg(solver_iterations=10, solver_ls_iterations=20))
    assert (capped.opt.iterations, capped.opt.ls_iterations) == (10, 20)
    assert capped.opt.cone == model.opt.cone and capped.opt.impratio == model.opt.impratio
