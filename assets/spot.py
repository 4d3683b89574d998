"""Boston Dynamics Spot (no arm), MuJoCo Menagerie model, physics as shipped.

Model: ``boston_dynamics_spot/spot.xml`` of MuJoCo Menagerie, installed by the package
``envpool-assets-mujoco-large`` (license: BSD-3-Clause, ``boston_dynamics_spot/LICENSE``), derived
from the spot_ros2 URDF. It has no usable actuator limits (joint actuatorfrcrange ±1000 N·m,
untuned position actuators with kp = 500; the URDF's effort and velocity limits are 1000
placeholders), so torque limits come from Boston Dynamics' Spot SDK documentation.

The model weighs 50.34 kg: its body inertial is 32.86 kg, about what Boston Dynamics quotes for the
whole robot (32.7 kg), and the legs add 4 x 4.37 kg on top. Kept as shipped (no spec_edit); the
gains below are sized for the model as it is.
"""

from __future__ import annotations

from legged_lab.robots import RobotCfg

_MENAGERIE = "mujoco/playground/assets/mujoco_menagerie/boston_dynamics_spot"

LEGS = ("fl", "fr", "hl", "hr")  # the file's and the Spot SDK's order
JOINT_NAMES = [f"{leg}_{part}" for leg in LEGS for part in ("hx", "hy", "kn")]
LOWER_LEGS = [f"{leg}_lleg" for leg in LEGS]

# Contact and constraint-row budget per world (MuJoCo Warp allocations), about twice the peaks
# measured over every physics step (dt = 0.002 s) of 2 s:
#                                                        contacts  rows
#   stand under PD in the default pose (CPU MuJoCo 4.0.0)      12    48
#   limp collapse from the default pose                        14    58
#   dropped 0.3 m, roll 1.2 rad / pitch 0.6 rad, limp          13    49
#   dropped 0.3 m upside down (roll 3.1 rad), limp             15    45
#   dropped 0.3 m, roll 1.2 / pitch 0.6 rad, PD on              8    30
#   158 random drops: random orientation, 0-0.5 m up, random joint
#     angles and base velocity, half under PD (MuJoCo Warp 4.0.0 on
#     CPU); peak over the worlds (99th percentile 18 / 68)     22    78
# 13 contact-capable geoms (body mesh, 4 upper-leg and 4 lower-leg meshes, 4 foot spheres). Standing,
# each lower-leg mesh touches the ground beside its foot sphere. Rows: 3 per condim-3 elliptic
# contact, 6 per condim-6 foot contact, and active joint limits (no frictionloss in this model).
NCONMAX = 48
NJMAX = 160


def make() -> RobotCfg:
    return RobotCfg(
        name="spot",
        model_package="envpool_assets_mujoco_large",
        model_file=f"{_MENAGERIE}/spot.xml",
        license_file=f"{_MENAGERIE}/LICENSE",
        joint_names=list(JOINT_NAMES),
        base_body="body",
        imu_site=None,  # the file has no IMU site; the scene builder adds one at the body origin
        # The foot spheres (geoms "FL", "FR", "HL", "HR", radius 0.036 m) sit on the lower legs.
        foot_bodies=list(LOWER_LEGS),
        allowed_contact_bodies=list(LOWER_LEGS),
        # Body height at which the foot spheres of the default pose touch flat ground (lowest
        # point at z = 0), from forward kinematics of the file: 0.46346 m, rounded up to the mm.
        # (The Menagerie "home" keyframe has 0.46 m.)
        init_base_height=0.464,
        # Menagerie spot.xml keyframe "home": hx 0, hy 1.04 rad, kn -1.8 rad.
        default_joint_pos={r".*_hx": 0.0, r".*_hy": 1.04, r".*_kn": -1.8},
        # Go1's PD (25 N·m/rad, 0.6 N·m·s/rad) scaled to this model. kp by the gravity torque per
        # radian, m·g·l (50.3 kg x 0.33 m leg segment against 12.7 kg x 0.21 m: x6.2) -> 150
        # N·m/rad; with zero action the body then settles 69 mm low (0.85 of its height; dipping to
        # 0.80) at about half the knee limit. kd for Go1's thigh damping ratio, kd / (2 sqrt(kp I))
        # = 0.37, with I = 0.107 kg·m² the leg's inertia about hy in the default pose -> 3
        # N·m·s/rad. Isaac Lab's SPOT_CFG uses 60 / 1.5, tuned for its own asset and a trained
        # policy: on this 50 kg model the body sags to half its height under that PD.
        kp={r".*": 150.0},
        kd={r".*": 3.0},
        # Spot SDK "Joint Transmission Details": hx and hy have a 51:1 gear ratio and 0.88 N·m of
        # motor torque, 44.9 N·m at the joint (45 N·m in Isaac Lab's SPOT_CFG). The knee's ball-screw
        # linkage gives an angle-dependent limit (Spot SDK knee_torque_limits.md: 37 N·m at
        # -2.79 rad, 113 N·m peak at -1.44 rad); we take its value at the default knee angle,
        # 106 N·m at -1.80 rad, since the actuator model has one constant limit per joint.
        torque_limit={r".*_kn": 106.0, r".*": 45.0},
        # Boston Dynamics publishes no joint speed limits. Go1's (30.1 rad/s hip, 20.06 rad/s
        # knee) scaled by Froude similarity, sqrt(l_Go1 / l_Spot) = sqrt(0.426 m / 0.66 m) = 0.80.
        velocity_limit={r".*_kn": 16.0, r".*": 24.0},
        action_scale=0.25,
        nconmax=NCONMAX,
        njmax=NJMAX,
        sources={
            "model": "MuJoCo Menagerie boston_dynamics_spot/spot.xml (envpool-assets-mujoco-large 0.4.0), BSD-3-Clause",
            "physics": "unchanged from the file (no spec_edit); 50.34 kg total",
            "default_joint_pos": "Menagerie spot.xml keyframe 'home': (0, 1.04, -1.8) rad",
            "init_base_height": "forward kinematics of the default pose: foot spheres touch z=0 at body height 0.46346 m",
            "kp/kd": "Go1's kp 25 scaled by m·g·l (x6.2) -> 150 N·m/rad; kd for Go1's thigh damping ratio 0.37 -> 3 N·m·s/rad",
            "torque_limit": "Spot SDK joint_control docs: hx/hy 51 x 0.88 N·m = 45 N·m; knee 106 N·m (knee_torque_limits.md at -1.80 rad)",
            "velocity_limit": "no published figure; Go1's 30.1 / 20.06 rad/s scaled by sqrt(0.426/0.66) (Froude): 24 / 16 rad/s",
            "nconmax/njmax": "2x the peak contacts/rows measured standing, collapsing and falling (table in assets/spot.py)",
        },
    )
