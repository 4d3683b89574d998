"""Faults injected into the settings of a training run: each stops with one error line naming the key,
before any env or run folder is made."""

from __future__ import annotations

from pathlib import Path

from legged_lab.train import main

TASK = "velocity-go1"
TINY = [f"task={TASK}", "device=cpu", "env.num_envs=2", "agent.max_iterations=1", "agent.num_steps_per_env=2",
        "eval_steps=0", "seed=1"]


def _runs(log_root: Path) -> list[Path]:
    folder = log_root / TASK
    return sorted(folder.iterdir()) if folder.is_dir() else []


def test_an_added_mass_that_leaves_no_mass_is_refused(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "env.events.base_mass.params.added_mass_range=[-100,-50]",
                                  f"log_root={tmp_path}"], "added_mass_range", "kg", "base")
    assert _runs(tmp_path) == []


def test_a_negative_friction_range_is_refused(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "env.events.ground_friction.params.friction_range=[-0.5,0.2]",
                                  f"log_root={tmp_path}"], "friction_range", ">= 0")


def test_a_negative_observation_clip_is_refused(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "env.observations.policy.terms.base_lin_vel.clip=-1.0",
                                  f"log_root={tmp_path}"], "env.observations.policy.terms.base_lin_vel.clip",
                           "positive")


def test_a_huge_num_envs_is_refused_naming_the_range(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, f"env.num_envs={10**12}", f"log_root={tmp_path}"], "env.num_envs", "<=")


def test_a_huge_seed_is_refused_naming_the_range(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, f"seed={2**70}", f"log_root={tmp_path}"], "seed", "<=")


def test_a_bad_joint_pattern_is_refused_naming_it(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "robot.kp={'[': 30.0}", f"log_root={tmp_path}"],
                           "env.robot.kp", "'['", "regular expression")


def test_a_robot_with_no_joints_is_refused_at_build(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "robot.joint_names=[]", f"log_root={tmp_path}"], "env.robot.joint_names")
    assert _runs(tmp_path) == []


def test_a_missing_robot_model_file_is_named(fault, tmp_path):
    fault.expect_cli_error(main, [*TINY, "robot.model_file=no_such_robot.xml", f"log_root={tmp_path}"],
                           "env.robot.model_file", "no_such_robot.xml")


def test_a_binary_calibration_file_is_named(fault, tmp_path):
    path = tmp_path / "weights.bin"
    path.write_bytes(bytes(range(256)) * 8)
    fault.expect_cli_error(main, [*TINY, f"robot.calibration={path}", f"log_root={tmp_path}"],
                           "weights.bin", "calibrated.yaml", "YAML")
