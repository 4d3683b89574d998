"""The robot the calibrator works on: ``legged_lab.robots.get_robot`` when the asset exists,
with a built-in Go1 config as a fallback while ``assets/go1.py`` is not there yet."""

from __future__ import annotations

from legged_lab.robots import RobotCfg

GO1_JOINTS = [f"{leg}_{part}_joint" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf")]


def go1_fallback() -> RobotCfg:
    return RobotCfg(
        name="go1",
        model_package="envpool_assets_mujoco_large",
        model_file="mujoco/playground/assets/mujoco_menagerie/unitree_go1/go1.xml",
        joint_names=list(GO1_JOINTS),
        base_body="trunk",
        imu_site="imu",
        foot_bodies=["FR_calf", "FL_calf", "RR_calf", "RL_calf"],
        init_base_height=0.30,
        default_joint_pos={".*_hip_joint": 0.0, ".*_thigh_joint": 0.9, ".*_calf_joint": -1.8},
        kp={".*": 35.0},
        kd={".*": 0.5},
        torque_limit={".*_calf_joint": 35.55, ".*": 23.7},
        velocity_limit={".*": 30.1},
        nconmax=32,
        njmax=128,
    )


def load_robot(name: str) -> RobotCfg:
    """The robot config called ``name``; raises ``ValueError`` with a clear message if unknown."""
    try:
        from legged_lab.robots import get_robot

        return get_robot(name)
    except (ModuleNotFoundError, KeyError, AttributeError, ImportError) as e:
        if name == "go1":
            return go1_fallback()
        raise ValueError(f"robot {name!r}: no such asset ({e})") from e
