"""Fields of a reference dataset (leading dimension T, one row per 100 Hz control step).

Kept apart from the controller so that the dataset loader imports without the QP solver
(the GPU machine has neither osqp nor threadpoolctl).
"""

FIELDS = {
    # name: per-step shape (T leading), meaning
    "time": ((), "s since the start of the run"),
    "episode": ((), "episode index (a fall starts a new one)"),
    "joint_pos": ((12,), "rad, robot joint order"),
    "joint_vel": ((12,), "rad/s"),
    "joint_torque": ((12,), "N·m applied from this row to the next (zero-order hold)"),
    "base_pos": ((3,), "m, world"),
    "base_quat": ((4,), "w x y z, world"),
    "base_lin_vel_b": ((3,), "m/s, base frame"),
    "base_rpy": ((3,), "rad, ZYX roll pitch yaw"),
    "base_ang_vel_b": ((3,), "rad/s, base frame"),
    "foot_pos": ((4, 3), "m, foot sphere centres, world, FR FL RR RL"),
    "foot_pos_b": ((4, 3), "m, foot sphere centres relative to the base, base frame"),
    "foot_vel": ((4, 3), "m/s, world"),
    "foot_contact": ((4,), "bool, foot touching the ground (measured)"),
    "contact_plan": ((4,), "bool, scheduled stance"),
    "phase": ((), "gait clock in [0, 1)"),
    "leg_phase": ((4,), "per-leg phase in [0, 1); stance below the duty factor"),
    "command": ((3,), "vx m/s, vy m/s, yaw rate rad/s; base (heading) frame"),
    "grf": ((4, 3), "N, MPC ground reaction forces on the robot, world"),
    "qpos": ((19,), "MuJoCo qpos (exact replay)"),
    "qvel": ((18,), "MuJoCo qvel (exact replay)"),
}
