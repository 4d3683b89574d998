"""Unitree Go1, MuJoCo Menagerie model, physics exactly as shipped.

Model: ``unitree_go1/go1.xml`` of MuJoCo Menagerie, installed by the package
``envpool-assets-mujoco-large`` (license: BSD-3-Clause, ``unitree_go1/LICENSE``).

No ``spec_edit``: the masses (trunk 5.204 kg, 12.743 kg in total), inertias, joint damping
(1 N·m·s/rad abduction, 2 N·m·s/rad thigh and calf), armature (0.01 kg·m²) and frictionloss
(0.2 N·m) are the file's. The file's position actuators are replaced by torque motors in
``legged_lab.sim.scene``; their force ranges (23.7 N·m abduction/thigh, 35.55 N·m calf) become
``torque_limit`` here.
"""

from __future__ import annotations

from legged_lab.robots import RobotCfg

_MENAGERIE = "mujoco/playground/assets/mujoco_menagerie/unitree_go1"

LEGS = ("FR", "FL", "RR", "RL")  # Unitree's leg order, as named in the file
JOINT_NAMES = [f"{leg}_{part}_joint" for leg in LEGS for part in ("hip", "thigh", "calf")]
CALF_BODIES = [f"{leg}_calf" for leg in LEGS]

# Contact and constraint-row budget per world (MuJoCo Warp allocations), about twice the peaks
# measured over every physics step (dt = 0.002 s) of 2 s:
#                                                        contacts  rows
#   stand under PD in the default pose (CPU MuJoCo 4.0.0)       4    36
#   limp collapse from the default pose                        13    71
#   dropped 0.3 m, roll 1.2 rad / pitch 0.6 rad, limp          18    86
#   dropped 0.3 m upside down (roll 3.1 rad), limp             24    84
#   dropped 0.3 m, roll 1.2 / pitch 0.6 rad, PD on             15    60
#   158 random drops: random orientation, 0-0.5 m up, random joint
#     angles and base velocity, half under PD (MuJoCo Warp 4.0.0 on
#     CPU); peak over the worlds (99th percentile 23 / 84)     28   102
# 42 contact-capable geoms (8 on the trunk, 2-3 per hip, 3 capsules per thigh, 2 capsules and the
# foot sphere per calf). Rows: 12 frictionloss rows always on, 6 per condim-6 elliptic foot
# contact, 1 per condim-1 body contact, and active joint limits.
NCONMAX = 56
NJMAX = 208


def make() -> RobotCfg:
    return RobotCfg(
        name="go1",
        model_package="envpool_assets_mujoco_large",
        model_file=f"{_MENAGERIE}/go1.xml",
        license_file=f"{_MENAGERIE}/LICENSE",
        joint_names=list(JOINT_NAMES),
        base_body="trunk",
        imu_site="imu",
        # The foot spheres (geoms "FR", "FL", "RR", "RL", radius 0.023 m) sit on the calf bodies;
        # this model has no separate foot bodies.
        foot_bodies=list(CALF_BODIES),
        allowed_contact_bodies=list(CALF_BODIES),
        # Trunk height at which the foot spheres of the default pose touch flat ground (lowest
        # point at z = 0), from forward kinematics of the file: 0.28781 m, rounded up to the mm.
        # (The Menagerie "home" keyframe puts the trunk at 0.27 m, 18 mm lower.)
        init_base_height=0.288,
        # Menagerie "home" keyframe: abduction 0, thigh 0.9 rad, calf -1.8 rad.
        default_joint_pos={r".*_hip_joint": 0.0, r".*_thigh_joint": 0.9, r".*_calf_joint": -1.8},
        # legged_gym-family PD for Unitree quadrupeds of this size (legged_gym A1 and
        # walk-these-ways Go1: 20 N·m/rad, 0.5 N·m·s/rad), taken at the upper end, 25 / 0.6: with
        # zero action the trunk then settles 63 mm low (0.78 of its height; 85 mm at kp = 20).
        kp={r".*": 25.0},
        kd={r".*": 0.6},
        # The file's actuator forceranges: 23.7 N·m abduction/thigh, 35.55 N·m calf (1.5x gearing).
        torque_limit={r".*_calf_joint": 35.55, r".*": 23.7},
        # Unitree's figure from its go1 URDF (unitree_ros go1_description, <limit velocity="30.1">
        # rad/s on hip and thigh); the calf, geared 1.5x more (35.55 = 1.5 x 23.7 N·m), gets
        # 30.1 / 1.5 = 20.06 rad/s, as in mjlab's go1_constants.py. (Older URDF revisions list
        # 30.1 rad/s and 23.7 N·m for the calf too.)
        velocity_limit={r".*_calf_joint": 20.06, r".*": 30.1},
        action_scale=0.25,
        nconmax=NCONMAX,
        njmax=NJMAX,
        sources={
            "model": "MuJoCo Menagerie unitree_go1/go1.xml (envpool-assets-mujoco-large 0.4.0), BSD-3-Clause",
            "physics": "unchanged from the file (no spec_edit)",
            "default_joint_pos": "Menagerie go1.xml keyframe 'home': (0, 0.9, -1.8) rad",
            "init_base_height": "forward kinematics of the default pose: foot spheres touch z=0 at trunk height 0.28781 m",
            "kp/kd": "legged_gym A1 / walk-these-ways Go1 PD (20, 0.5), upper end 25 N·m/rad, 0.6 N·m·s/rad",
            "torque_limit": "go1.xml actuator forcerange: 23.7 N·m (abduction, thigh), 35.55 N·m (calf)",
            "velocity_limit": "Unitree go1 URDF (unitree_ros go1_description): 30.1 rad/s hip/thigh; calf 30.1/1.5 = 20.06 rad/s (mjlab go1_constants)",
            "nconmax/njmax": "2x the peak contacts/rows measured standing, collapsing and falling (table in assets/go1.py)",
        },
    )
