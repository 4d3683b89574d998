"""The generator's dataset: replay, shapes, metadata and the loader."""

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from legged_lab.robots import get_robot
from legged_lab.sim.scene import SceneCfg, build_model
from tools.reference import dataset
from tools.reference.__main__ import main
from tools.reference.rollout import FIELDS


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "go1_trot"
    # A 2.5 s sweep: stand (hold 0.8 s), ramp to full forward speed 1.0 m/s, on to backward.
    rc = main(["robot=go1", "gait=trot", "duration=2.5", f"out={out}", "seed=0", "hold=0.8", "ramp=0.4", "quiet=1"])
    assert rc == 0
    return out


def test_files_shapes_and_metadata(generated):
    arrays, meta = dataset.load(generated)
    n = 250  # 2.5 s at 100 Hz
    for k, (shape, _) in FIELDS.items():
        assert arrays[k].shape == (n, *shape), k
        assert meta["fields"][k]["shape"] == ["T", *shape]
        assert np.all(np.isfinite(arrays[k].astype(float))), k
    assert meta["robot"] == "go1" and meta["num_steps"] == n
    assert meta["rates"]["physics_hz"] == 500.0 and meta["rates"]["control_hz"] == 100.0 and meta["rates"]["log_hz"] == 100.0
    assert meta["gait"]["name"] == "trot" and meta["gait"]["offsets"] == [0.0, 0.5, 0.5, 0.0]
    assert set(meta["command"]["ranges"]) == {"vx", "vy", "yaw_rate"}
    assert "mpc" in meta["controller"] and "swing" in meta["controller"]
    for key in ("vx_rms_error", "vy_rms_error", "yaw_rate_rms_error", "torque_rms", "torque_peak", "falls"):
        assert key in meta["baseline"]
    assert meta["baseline"]["falls"] == 0
    json.dumps(meta)
    # Consistency of the logged fields with each other.
    assert np.allclose(arrays["time"], np.arange(n) * 0.01)
    assert np.allclose(arrays["joint_pos"], arrays["qpos"][:, 7:])
    assert np.allclose(arrays["base_pos"], arrays["qpos"][:, :3])
    assert np.allclose(arrays["base_ang_vel_b"], arrays["qvel"][:, 3:6])
    assert arrays["command"][:, 0].max() > 0.5  # the sweep reached forward speed
    assert np.abs(arrays["joint_torque"]).max() <= 35.55 + 1e-9


def test_replayed_torques_reproduce_motion(generated):
    """Open-loop replay of the logged torques from logged states reproduces the logged joints.

    The log holds the torque applied from each row to the next (zero-order hold over the 5 physics
    steps of a control step) and the full qpos/qvel, so replay on the same model is the same
    computation except for MuJoCo's solver warm start (zeroed by mj_resetData here, carried over in
    the run). Measured on MuJoCo 4.0.0 CPU: bitwise identical (error 0) over 0.5 s from every start
    tried. Tolerance 1e-4 rad leaves room for other CPUs/BLAS; a wrong torque row (off by one
    step) or a torque that is not what was applied gives errors of 1e-2 rad and more within 0.1 s.
    """
    arrays, _ = dataset.load(generated)
    robot = get_robot("go1")
    model = build_model(robot, SceneCfg(timestep=0.002))
    data = mujoco.MjData(model)
    horizon = 50  # 0.5 s
    for k0 in (0, 100, 190):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = arrays["qpos"][k0]
        data.qvel[:] = arrays["qvel"][k0]
        err = 0.0
        for k in range(k0, k0 + horizon):
            data.ctrl[:] = arrays["joint_torque"][k]
            for _ in range(5):
                mujoco.mj_step(model, data)
            err = max(err, np.abs(data.qpos[7:] - arrays["joint_pos"][k + 1]).max())
        assert err < 1e-4, (k0, err)
    # The check has teeth: torques shifted by one control step do not reproduce the motion.
    mujoco.mj_resetData(model, data)
    data.qpos[:] = arrays["qpos"][100]
    data.qvel[:] = arrays["qvel"][100]
    for k in range(100, 110):
        data.ctrl[:] = arrays["joint_torque"][k + 1]
        for _ in range(5):
            mujoco.mj_step(model, data)
    assert np.abs(data.qpos[7:] - arrays["joint_pos"][110]).max() > 1e-3


def test_loader_round_trip(generated):
    arrays, _ = dataset.load(generated)
    ds = dataset.ReferenceDataset(generated, device="cpu", seed=0)
    assert len(ds) == 250
    for k, v in arrays.items():
        t = ds.data[k]
        assert t.shape == v.shape
        if t.is_floating_point():
            assert t.dtype == torch.float32
            assert np.allclose(t.numpy(), v, atol=1e-5, rtol=1e-6)
        else:
            assert np.array_equal(t.numpy(), v)
    s = ds.sample_states(64)
    assert s["joint_pos"].shape == (64, 12) and s["foot_pos"].shape == (64, 4, 3)
    w = ds.sample_windows(8, 20, fields=["time", "joint_pos", "episode"])
    assert set(w) == {"time", "joint_pos", "episode"}
    assert w["joint_pos"].shape == (8, 20, 12)
    assert torch.allclose(w["time"][:, 1:] - w["time"][:, :-1], torch.full((8, 19), 0.01), atol=1e-5)


def test_windows_stay_inside_episodes(tmp_path):
    n = 100
    log = {k: np.zeros((n, *shape)) for k, (shape, _) in FIELDS.items()}
    log["time"] = np.arange(n) * 0.01
    log["episode"] = np.repeat([0, 1, 2], [30, 15, 55]).astype(np.int64)
    dataset.save(tmp_path / "synthetic", log, {"robot": "go1"})
    ds = dataset.ReferenceDataset(tmp_path / "synthetic.npz", seed=1)
    starts = ds.window_starts(20).numpy()
    assert set(starts) == set(range(0, 11)) | set(range(45, 81))  # the 15-step episode fits none
    w = ds.sample_windows(200, 20)
    ep = w["episode"]
    assert torch.all(ep == ep[:, :1])
    with pytest.raises(ValueError, match="episode"):
        ds.sample_windows(1, 60)


def test_sweep_off_gives_seeded_random_commands_only(capsys):
    """``sweep=0``: after the first stand every target is a seeded random command, so two seeds share
    only that stand (a held-out set must not repeat the axis sweep that every seed starts with)."""
    from tools.reference.commands import ROBOT_RANGES, CommandSchedule

    with_sweep = CommandSchedule(ROBOT_RANGES["go1"], 30.0, seed=0).targets
    a = CommandSchedule(ROBOT_RANGES["go1"], 30.0, seed=0, sweep=False).targets
    b = CommandSchedule(ROBOT_RANGES["go1"], 30.0, seed=1, sweep=False).targets
    assert np.array_equal(with_sweep[1], [1.0, 0.0, 0.0])  # the sweep's first target: full forward speed
    assert np.array_equal(a[0], [0.0, 0.0, 0.0]) and np.array_equal(b[0], [0.0, 0.0, 0.0])
    assert not np.any(np.all(a[1:, None] == with_sweep[None, 1:8], -1))  # no sweep target repeats
    assert np.all(np.abs(a[1:] - b[1:]).max(-1) > 0)  # other seed, other commands
    assert main(["robot=go1", "sweep=2", "quiet=1"]) == 2
    assert "sweep: expected 1" in capsys.readouterr().err


@pytest.mark.parametrize(("arg", "message"), [
    ("duration=-1", "duration: expected a number > 0 (s), got '-1'"),
    ("duration=nan", "duration: expected a number > 0 (s), got 'nan'"),
    ("seed=1.5", "seed: expected an integer, got '1.5'"),
    ("vx=1", "vx: expected 2 comma-separated numbers LOW,HIGH, got '1'"),
    ("command=0.5,0", "command: expected 3 comma-separated numbers vx,vy,yaw_rate, got '0.5,0'"),
    ("hold=-1", "hold: expected a number >= 0 (s), got '-1'"),
    ("horizon=0", "horizon: expected an integer > 0 (MPC steps), got '0'"),
    ("precision=16", "precision: expected 64 or 32, got '16'"),
])
def test_cli_names_the_bad_key_before_running(arg, message, capsys, tmp_path):
    assert main(["robot=go1", "gait=trot", arg, f"out={tmp_path / 'ref'}", "quiet=1"]) == 2
    assert f"error: {message}" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # stopped before the rollout wrote anything


def test_cli_keeps_an_existing_dataset_unless_told(generated, capsys):
    before = {p: p.read_bytes() for p in dataset.paths(generated)}
    assert main(["robot=go1", "gait=trot", "duration=0.1", f"out={generated}", "quiet=1"]) == 2
    assert "already exist; give another out= or overwrite=1" in capsys.readouterr().err
    assert all(p.read_bytes() == data for p, data in before.items())


def test_cli_overwrite_replaces_a_dataset(tmp_path):
    out = tmp_path / "short"
    assert main(["robot=go1", "gait=trot", "duration=0.2", f"out={out}", "quiet=1"]) == 0
    meta = dataset.load(out)[1]
    assert meta["num_steps"] == 20
    # 0.2 s is inside the 0.5 s settle time: no tracking error to report, and it says so rather than NaN.
    assert meta["baseline"]["tracked_steps"] == 0 and meta["baseline"]["vx_rms_error"] is None
    assert main(["robot=go1", "gait=trot", "duration=0.3", f"out={out}", "quiet=1", "overwrite=1"]) == 0
    assert dataset.load(out)[1]["num_steps"] == 30


def test_dataset_paths_keep_dots_in_the_name():
    # A dot in the name is not a suffix: go1_2.5s and go1_2.7s must not both become go1_2.npz.
    assert dataset.paths("d/go1_2.5s") == (Path("d/go1_2.5s.npz"), Path("d/go1_2.5s.json"))
    assert dataset.paths("d/go1.npz") == dataset.paths("d/go1.json") == (Path("d/go1.npz"), Path("d/go1.json"))


def test_load_names_the_file_that_is_not_a_dataset(tmp_path):
    n = 10
    log = {k: np.zeros((n, *shape)) for k, (shape, _) in FIELDS.items()}
    log["episode"] = np.zeros(n, dtype=np.int64)
    dataset.save(tmp_path / "ok", log, {"robot": "go1"})
    arrays, meta = dataset.load(tmp_path / "ok")
    assert meta["robot"] == "go1" and arrays["joint_pos"].shape == (n, 12)
    (tmp_path / "ok.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"ok.json: not valid JSON at line 1"):
        dataset.load(tmp_path / "ok")
    (tmp_path / "ok.npz").write_text("not a zip")
    with pytest.raises(ValueError, match=r"ok.npz: not a reference dataset's arrays"):
        dataset.load(tmp_path / "ok")
    np.savez(tmp_path / "ok.npz", time=np.zeros(n))
    with pytest.raises(ValueError, match=r"ok.npz: lacks the fields \['episode', 'joint_pos'"):
        dataset.load(tmp_path / "ok")
