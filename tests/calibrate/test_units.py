"""Fast unit tests: metrics, effect library, calibrated.yaml, CLI errors."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from legged_lab.calibration import (
    CalibrationError,
    actuator_effects,
    load_calibration,
    validate_effects,
    write_calibration,
)
from tools.calibrate import effects as fx
from tools.calibrate.metrics import noise_sigma, sliced_wasserstein, wasserstein1
from tools.calibrate.robot import load_robot

ROOT = Path(__file__).resolve().parents[2]


def test_noise_sigma_recovers_white_noise_on_smooth_signal():
    rng = np.random.default_rng(0)
    t = np.arange(20000) * 0.002
    x = np.stack([0.5 * np.sin(2 * np.pi * 2 * t), np.cos(2 * np.pi * 0.3 * t)], 1)
    est = noise_sigma(x + rng.normal(0, 1e-3, x.shape), "q")
    assert np.allclose(est, 1e-3, rtol=0.05)


def test_wasserstein():
    rng = np.random.default_rng(0)
    a = rng.normal(0, 1, 5000)
    assert abs(wasserstein1(a, a + 0.5) - 0.5) < 1e-6
    x = rng.normal(size=(2000, 3))
    assert sliced_wasserstein(x, x) < 1e-9 < sliced_wasserstein(x, x + 1.0)


def test_effect_contract_roundtrip():
    names = load_robot("go1").joint_names
    mp = fx.ModelParams(*(np.zeros(12) for _ in range(8)), delay_steps=np.zeros(12, int))
    cases = {
        "coulomb_friction": ([2], [0.9]), "torque_speed_limit": ([2, 5], [23.7, 15.0, 20.0, 12.0]),
        "actuator_latency": ([11], [0.006]), "pd_gain_scale": ([], [0.8, 1.2]), "payload": ([], [1.5, 0.05, 0, 0.02]),
        "foot_friction": ([], [0.35]), "encoder_offset": ([1], [-0.04]),
    }
    for typ, (idx, vals) in cases.items():
        e = fx.to_contract(typ, [names[i] for i in idx], np.array(vals, float))
        validate_effects([e], names)
        i2, v2 = fx.from_contract(e, names)
        assert np.allclose(v2, vals) and i2 == idx
        fx.apply(mp, typ, idx, vals)


def test_catalogue_follows_the_contract_table():
    """The catalogue's effect types, joints rule, parameter names and SI units are the contract's."""
    from legged_lab.effects import EFFECT_TYPES

    table = {
        "coulomb_friction": ("required", {"frictionloss": "N·m"}),
        "viscous_damping": ("required", {"damping": "N·m·s/rad"}),
        "armature": ("required", {"armature": "kg·m²"}),
        "backlash": ("required", {"backlash": "rad"}),
        "encoder_offset": ("required", {"encoder_offset": "rad"}),
        "motor_strength": ("required", {"motor_strength": "1"}),
        "torque_speed_limit": ("required", {"stall_torque": "N·m", "no_load_speed": "rad/s"}),
        "actuator_latency": ("optional", {"latency": "s"}),
        "pd_gain_scale": ("none", {"kp": "1", "kd": "1"}),
        "payload": ("none", {"mass": "kg", "com": "m"}),
        "foot_friction": ("none", {"mu": "1"}),
    }
    assert list(EFFECT_TYPES) == list(table)
    for name, (joints, units) in table.items():
        et = EFFECT_TYPES[name]
        assert et.joints == joints and {p.name: p.unit for p in et.params} == units, name


@pytest.mark.parametrize("effect, ok", [
    ({"type": "encoder_offset", "joints": ["FR_hip_joint"], "params": {"FR_hip_joint": -0.05}}, True),
    ({"type": "viscous_damping", "joints": ["FR_hip_joint"], "params": {"FR_hip_joint": -0.5}}, False),
    ({"type": "torque_speed_limit", "joints": ["FR_hip_joint"],
      "params": {"FR_hip_joint": {"stall_torque": 20.0, "no_load_speed": 0.0}}}, False),
    ({"type": "actuator_latency", "joints": [], "params": {"latency": -0.002}}, False),
    ({"type": "foot_friction", "joints": [], "params": {"mu": 0.0}}, False),
    ({"type": "foot_friction", "joints": ["FR_hip_joint"], "params": {"mu": 0.5}}, False),
    ({"type": "payload", "joints": [], "params": {"mass": 1.0, "com": [0.0, 0.1]}}, False),
    ({"type": "backlash", "joints": [], "params": {}}, False),
])
def test_catalogue_validation(effect, ok):
    names = load_robot("go1").joint_names
    if ok:
        assert validate_effects([effect], names)[0]["params"] == effect["params"]
    else:
        with pytest.raises(CalibrationError, match=r"effects\[0\]"):
            validate_effects([effect], names)


def test_calibrated_yaml(tmp_path):
    robot = load_robot("go1")
    effects = [{"type": "coulomb_friction", "joints": ["FR_calf_joint"], "params": {"FR_calf_joint": 0.9}},
               {"type": "actuator_latency", "joints": [], "params": {"latency": 0.01}},
               {"type": "motor_strength", "joints": ["FL_thigh_joint"], "params": {"FL_thigh_joint": 0.8}}]
    p = tmp_path / "calibrated.yaml"
    write_calibration(p, "go1", effects)
    loaded = load_calibration(p, robot)
    assert loaded == validate_effects(effects, robot.joint_names)
    act = actuator_effects(loaded, robot.joint_names)
    assert act["delay_steps"] == [5] * 12 and act["motor_strength"][4] == 0.8
    # the scene applies the model-level effects
    from legged_lab.sim.scene import SceneCfg, build_model

    robot.calibration = str(p)
    m = build_model(robot, SceneCfg(fixed_base=True))
    assert abs(m.dof_frictionloss[m.joint("FR_calf_joint").dofadr[0]] - 0.9) < 1e-9
    # errors name the file and the field
    bad = tmp_path / "bad.yaml"
    bad.write_text('format_version: "1"\nrobot: go1\neffects:\n  - {type: coulomb_friction, joints: [FR_calf_joint], params: {FR_calf_joint: -1}}\n')
    with pytest.raises(CalibrationError, match=r"bad.yaml.*params.FR_calf_joint"):
        load_calibration(bad, robot)
    bad.write_text('format_version: "1"\nrobot: go1\neffects:\n  - {type: warp_drive, joints: [], params: {}}\n')
    with pytest.raises(CalibrationError, match=r"unknown effect"):
        load_calibration(bad, robot)


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "tools.calibrate", *map(str, args), "--quiet"], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_cli_missing_and_malformed(tmp_path):
    r = _cli(tmp_path / "nope.mcap", "--out", tmp_path / "o")
    assert r.returncode != 0 and "no such file" in r.stderr and "Traceback" not in r.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not mcap" * 10)
    r = _cli(junk, "--out", tmp_path / "o")
    assert r.returncode != 0 and "junk.mcap" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = _cli(junk, "--out", tmp_path / "o", "--device", "gpu")  # in this command line's own flags
    assert r.returncode == 2 and r.stderr.strip() == "error: --device: expected 'cpu', 'cuda' or 'cuda:N', got 'gpu'"
    (tmp_path / "taken").write_text("a file the user keeps")
    r = _cli(junk, "--out", tmp_path / "taken")  # refused before the recordings are even read
    assert r.returncode == 2 and r.stderr.strip().startswith("error: --out:") and "is a file" in r.stderr
    assert (tmp_path / "taken").read_text() == "a file the user keeps"
    r = _cli(junk, "--out", tmp_path / "taken" / "sub")
    assert r.returncode == 2 and "is a file, so" in r.stderr and "cannot be created" in r.stderr
    assert not (tmp_path / "o").exists()  # the bad recording above left no empty output folder


def test_cli_bad_content(tmp_path):
    """A well-formed file that the calibrator cannot use: unknown robot, too short."""
    from legged_lab.io import RecordingWriter

    names = load_robot("go1").joint_names
    p = tmp_path / "short.mcap"
    stand = np.tile([0.0, 0.9, -1.8], 4)  # the default pose: inside every joint's range
    with RecordingWriter(p, "go1", "fixed_base", names, base_pos=(0, 0, 0.6), base_quat=(1, 0, 0, 0)) as w:
        for i in range(300):
            t = i * 0.002
            w.joint_commands(t, stand, np.zeros(12), np.zeros(12), np.full(12, 30.0), np.full(12, 0.8))
            w.joint_states(t, stand, np.zeros(12), np.zeros(12))
    r = _cli(p, "--out", tmp_path / "o", "--robot", "no_such_robot")
    assert r.returncode != 0 and "no_such_robot" in r.stderr and "Traceback" not in r.stderr, r.stderr
    r = _cli(p, "--out", tmp_path / "o")
    assert r.returncode != 0 and "too short" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_trace_figure_of_a_held_joint_draws_without_nan(tmp_path):
    """A joint held still (constant signal) and a model far from the data (equal bin edges, empty
    histograms, 0/0 densities): the figure is drawn without a RuntimeWarning."""
    import types
    import warnings

    import torch

    from tools.calibrate.metrics import SIGNALS
    from tools.calibrate.report import _fig_traces

    rng = np.random.default_rng(0)
    real = {key: np.zeros((3, 50, 2)) for key in SIGNALS}  # every real signal constant
    model = {key: torch.as_tensor(100.0 + rng.normal(size=(3, 50, 2))) for key in SIGNALS}  # far off
    extra = {"real_hold": types.SimpleNamespace(data=real), "joint_names": ["a_joint", "b_joint"],
             "traces": {"nominal": model, "calibrated": model}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        _fig_traces(extra, 1, tmp_path / "traces.png")
    assert (tmp_path / "traces.png").stat().st_size > 1000


def test_mmd_of_two_draws_of_one_distribution_is_near_zero():
    """The unbiased estimator has mean zero for equal distributions: two independent draws give a
    value within a few of its standard deviations (~1/n) of 0, while a unit shift is far above."""
    from tools.calibrate.metrics import mmd2_unbiased

    rng = np.random.default_rng(1)
    x, y = rng.normal(size=(600, 3)), rng.normal(size=(600, 3))
    assert abs(mmd2_unbiased(x, y, 1.0)) < 0.005
    assert mmd2_unbiased(x, y + 1.0, 1.0) > 0.1


def test_mmd_of_a_gaussian_shift_matches_the_closed_form():
    """P = N(0, I_d), Q = N(delta, I_d), Gaussian kernel of bandwidth h:
    MMD^2 = 2 (h^2 / (h^2 + 2))^(d/2) (1 - exp(-|delta|^2 / (2 (h^2 + 2))))."""
    from tools.calibrate.metrics import mmd2_unbiased

    rng = np.random.default_rng(2)
    d, h = 2, 1.5
    delta = np.array([0.8, -0.4])
    x, y = rng.normal(size=(1500, d)), rng.normal(size=(1500, d)) + delta
    c = h**2 / (h**2 + 2)
    exact = 2 * c ** (d / 2) * (1 - np.exp(-(delta @ delta) / (2 * (h**2 + 2))))
    assert mmd2_unbiased(x, y, h) == pytest.approx(exact, rel=0.1)


def test_median_bandwidth_of_a_standard_normal():
    """For two independent N(0, I_d) points |x - y|^2 / 2 is chi^2_d: the median distance is
    sqrt(2 * median(chi^2_d)), 1.664 for d = 2 (sqrt(2 * 1.3863))."""
    from tools.calibrate.metrics import median_bandwidth

    x = np.random.default_rng(3).normal(size=(1000, 2))
    assert median_bandwidth(x) == pytest.approx(np.sqrt(2 * 2 * np.log(2)), rel=0.05)
