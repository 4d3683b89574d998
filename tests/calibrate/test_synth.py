"""Tests of the synthetic ground-truth generator (tools/calibrate/synth): fast, CPU only.

Each effect is checked against null on an analytic property, on short (1–4 s) noise-free runs.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from legged_lab.io.recording import read_recording
from tools.calibrate.synth import (
    CASES,
    EFFECT_TYPES,
    NO_NOISE,
    Excitation,
    Segment,
    SynthCase,
    effect_from_dict,
    generate,
    generate_case,
    get_case,
    simulate,
)
from tools.calibrate.synth.__main__ import main as cli_main
from tools.calibrate.synth.effects import CONCEALED_TYPES, external_joint_torque
from tools.calibrate.synth.model import DEFAULT_POSE, JOINT_NAMES, TIMESTEP, build_robot

J = len(JOINT_NAMES)
CONTRACT_TYPES = {
    "coulomb_friction",
    "viscous_damping",
    "armature",
    "backlash",
    "encoder_offset",
    "motor_strength",
    "torque_speed_limit",
    "actuator_latency",
    "pd_gain_scale",
    "payload",
    "foot_friction",
}
HOLD = Excitation(segments=(Segment("hold", 10.0),), kp=30.0, kd=0.8)
RAMP = Excitation(segments=(Segment("ramp", 10.0, f_min=0.1, f_max=0.1),), kp=30.0, kd=0.8, taper_s=0.1)
CHIRP = Excitation(segments=(Segment("chirp", 10.0, f_min=0.5, f_max=3.0, max_speed=6.0),), kp=30.0, kd=0.8)
STEPS = Excitation(segments=(Segment("steps", 10.0, amplitude=0.5, dwell_s=(0.2, 0.4)),), kp=30.0, kd=0.8)


def stand(effects=(), excitation=HOLD, **kw) -> SynthCase:
    """A noise-free stand case with the given hidden effects (json form)."""
    return SynthCase("test", "fixed_base", tuple(effects), excitation, noise=NO_NOISE, seed=3, **kw)


def fx(typ, joints, params):
    return {"type": typ, "joints": joints, "params": params}


def j(name: str) -> int:
    return JOINT_NAMES.index(name)


def commanded_position(s):
    """(N, J) rad: the position command last sent at or before each sample of a SimResult."""
    idx = np.searchsorted(s.commands.time, s.time + 1e-9, side="right") - 1
    return s.commands.position[idx]


def held_commands(rec):
    """The command each joint-state sample was produced under (latest command at or before it)."""
    idx = np.searchsorted(rec.joint_commands.time, rec.joint_states.time + 1e-7, side="right") - 1
    assert (idx >= 0).all()
    c = rec.joint_commands
    return c.position[idx], c.velocity[idx], c.effort[idx], c.kp[idx], c.kd[idx]


# ---------------------------------------------------------------------------------------------
# benchmark and contract form
# ---------------------------------------------------------------------------------------------


def test_benchmark_covers_every_contract_effect():
    assert len(CASES) >= 14
    assert set(EFFECT_TYPES) == CONTRACT_TYPES
    assert CASES["null"].effects == () and CASES["null_floor"].effects == ()
    seen = set()
    for name, case in CASES.items():
        assert case.name == name and case.setup in ("fixed_base", "floating_base")
        d = case.to_dict()
        json.dumps(d)  # json-serialisable
        for e in d["effects"]:
            assert set(e) == {"type", "joints", "params"}
            seen.add(e["type"])
            assert effect_from_dict(e).to_dict() == e
        h = case.holdout()
        assert h.seed != case.seed and h.effects == case.effects and h.time_offset_s != case.time_offset_s
    assert seen - set(CONCEALED_TYPES) == CONTRACT_TYPES
    assert seen & set(CONCEALED_TYPES) == set(CONCEALED_TYPES)  # every concealed physics has a case
    assert CASES["payload"].setup == CASES["foot_friction"].setup == "floating_base"
    assert (
        CASES["concealed_holdout_excitation"].holdout().excitation
        != CASES["concealed_holdout_excitation"].excitation
    )


@pytest.mark.parametrize(
    "bad",
    [
        fx("coulomb_friction", ["FR_calf_joint"], {"FL_calf_joint": 0.5}),
        fx("coulomb_friction", ["nope_joint"], {"nope_joint": 0.5}),
        fx("viscous_damping", ["FR_calf_joint"], {"FR_calf_joint": -1.0}),
        fx("backlash", ["FR_calf_joint"], {"FR_calf_joint": 0.0}),
        fx("torque_speed_limit", ["FR_calf_joint"], {"FR_calf_joint": {"stall_torque": 20.0}}),
        fx("actuator_latency", [], {"delay": 0.01}),
        fx("pd_gain_scale", ["FR_calf_joint"], {"kp": 1.0, "kd": 1.0}),
        fx("payload", [], {"mass": 1.0, "com": [0.0, 0.0]}),
        fx("foot_friction", [], {"mu": 0.0}),
        fx("gremlins", [], {}),
    ],
)
def test_bad_effects_are_rejected(bad):
    with pytest.raises(ValueError):
        effect_from_dict(bad)


def test_model_keeps_shipped_physics_and_applies_model_effects():
    r = build_robot("floating_base")
    m = r.model
    assert m.opt.timestep == TIMESTEP and m.nu == J and m.nkey == 0
    np.testing.assert_allclose(m.dof_damping[r.dof_adr], [1, 2, 2] * 4)
    np.testing.assert_allclose(m.dof_armature[r.dof_adr], 0.01)
    np.testing.assert_allclose(m.dof_frictionloss[r.dof_adr], 0.2)
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], [23.7, 23.7, 35.55] * 4)
    assert list(m.actuator_trnid[:, 0]) == [m.joint(n).id for n in JOINT_NAMES]
    np.testing.assert_allclose(m.geom_friction[r.foot_geoms, 0], 0.8)
    base_mass = m.body_subtreemass[0]

    effects = [
        effect_from_dict(fx("coulomb_friction", ["FR_calf_joint"], {"FR_calf_joint": 0.9})),
        effect_from_dict(fx("viscous_damping", ["FL_calf_joint"], {"FL_calf_joint": 0.6})),
        effect_from_dict(fx("armature", ["RR_calf_joint"], {"RR_calf_joint": 0.03})),
        effect_from_dict(fx("foot_friction", [], {"mu": 0.35})),
        effect_from_dict(fx("payload", [], {"mass": 1.5, "com": [0.05, 0.0, 0.02]})),
        effect_from_dict(fx("motor_strength", ["RL_calf_joint"], {"RL_calf_joint": 1.2})),
    ]
    r2 = build_robot("floating_base", effects)
    m2 = r2.model
    assert m2.dof_frictionloss[r2.dof_adr[j("FR_calf_joint")]] == 0.9
    assert m2.dof_damping[r2.dof_adr[j("FL_calf_joint")]] == 0.6
    assert m2.dof_armature[r2.dof_adr[j("RR_calf_joint")]] == 0.03
    np.testing.assert_allclose(m2.geom_friction[r2.foot_geoms, 0], 0.35)
    assert math.isclose(m2.body_subtreemass[0], base_mass + 1.5)
    np.testing.assert_allclose(m2.body_pos[m2.body("payload").id], [0.05, 0.0, 0.02])
    assert m2.body_parentid[m2.body("payload").id] == r2.trunk_body
    assert math.isclose(m2.actuator_ctrlrange[j("RL_calf_joint"), 1], 35.55 * 1.2)

    fixed = build_robot("fixed_base", base_pos=(0, 0, 0.6)).model
    assert fixed.nq == J  # freejoint removed: the trunk is welded
    np.testing.assert_allclose(fixed.body_pos[fixed.body("trunk").id], [0, 0, 0.6])


# ---------------------------------------------------------------------------------------------
# recordings
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name,encoding", [("null", "json"), ("null_floor", "json"), ("null", "ros2"), ("null_floor", "ros2")]
)
def test_generated_recording_reads_back(tmp_path, name, encoding):
    case = get_case(name)
    md = generate(case, tmp_path / "r.mcap", 2.0, encoding=encoding)
    rec = read_recording(md["path"], joint_names=list(JOINT_NAMES))
    assert rec.robot == "go1" and rec.setup == case.setup and rec.control == "joint_pd"
    assert rec.joint_names == list(JOINT_NAMES)
    js, jc = rec.joint_states, rec.joint_commands
    assert js.position.shape == js.velocity.shape == js.effort.shape == (1000, J)
    assert (
        jc.position.shape == (md["n_joint_commands"], J) and jc.kp.shape == jc.kd.shape == jc.position.shape
    )
    for a in (js.position, js.velocity, js.effort, jc.position, jc.velocity, jc.effort, jc.kp, jc.kd):
        assert np.isfinite(a).all()
    assert js.time[0] == pytest.approx(case.time_offset_s) and np.all(np.diff(js.time) > 0)
    np.testing.assert_allclose(np.diff(js.time), TIMESTEP, atol=1e-6)
    assert np.all(np.diff(jc.time) > 0)
    assert np.abs(js.effort).max() <= 35.55 + 2.0  # limit plus a generous noise margin
    if case.setup == "fixed_base":
        np.testing.assert_allclose(rec.base_pos, case.base_pos)
        np.testing.assert_allclose(rec.base_quat, case.base_quat)
        assert rec.imu is None and rec.base_pose is None
    else:
        assert rec.imu.orientation.shape == (1000, 4) and rec.imu.angular_velocity.shape == (1000, 3)
        assert rec.base_pose.position.shape == (200, 3) and rec.base_pose.orientation.shape == (200, 4)
        for a in (
            rec.imu.orientation,
            rec.imu.angular_velocity,
            rec.imu.linear_acceleration,
            rec.base_pose.position,
        ):
            assert np.isfinite(a).all()
        np.testing.assert_allclose(np.linalg.norm(rec.imu.orientation, axis=1), 1.0, atol=1e-9)
        # standing still-ish: the accelerometer reads about +g along the body z axis
        assert np.mean(rec.imu.linear_acceleration[:, 2]) == pytest.approx(9.81, abs=0.5)
        assert rec.base_pose.position[:, 2].min() > 0.2
    # the description does not give the truth away
    assert "null" not in rec.description


def test_same_seed_gives_identical_files(tmp_path):
    case = get_case("backlash")
    a = generate(case, tmp_path / "a.mcap", 1.0, seed=4)
    b = generate(case, tmp_path / "b.mcap", 1.0, seed=4)
    c = generate(case, tmp_path / "c.mcap", 1.0, seed=5)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    assert (tmp_path / "a.mcap").read_bytes() != (tmp_path / "c.mcap").read_bytes()
    assert a["effects"] == b["effects"] == c["effects"]
    # a shorter run with the same seed is a prefix of a longer one
    short, long_ = simulate(case, 0.6, seed=4), simulate(case, 1.0, seed=4)
    np.testing.assert_array_equal(short.position, long_.position[: len(short.time)])


def test_generate_case_and_cli(tmp_path, capsys):
    case = get_case("concealed_time_offset")
    out = generate_case(case, tmp_path / "case", 3.0)  # past the 2 s hold that starts its program
    assert out["truth"] == [e for e in case.to_dict()["effects"]]
    fit, hold = read_recording(out["fit"][0]), read_recording(out["holdout"][0])
    assert fit.joint_states.time[0] == pytest.approx(1_700_000_000.25, abs=1e-6)
    assert hold.joint_states.time[0] == pytest.approx(1_700_003_600.75, abs=1e-6)
    assert np.all(np.diff(fit.joint_states.time) > 0) and np.all(np.diff(fit.joint_commands.time) > 0)
    np.testing.assert_allclose(np.diff(fit.joint_commands.time), 0.02, atol=1e-6)  # 50 Hz commands
    assert not np.allclose(fit.joint_commands.position, hold.joint_commands.position)
    truth = json.loads((tmp_path / "case" / "truth.json").read_text())
    assert truth["truth"] == out["truth"]

    assert cli_main(["--list"]) == 0
    assert "foot_friction" in capsys.readouterr().out
    assert (
        cli_main(
            [
                "--case",
                "armature",
                "--out",
                str(tmp_path / "x.mcap"),
                "--duration",
                "0.5",
                "--encoding",
                "ros2",
            ]
        )
        == 0
    )
    printed = json.loads(capsys.readouterr().out)
    assert printed["effects"] == get_case("armature").to_dict()["effects"]
    assert read_recording(tmp_path / "x.mcap").joint_states.position.shape == (250, J)
    with pytest.raises(SystemExit):
        cli_main(["--case", "no_such_case", "--out", str(tmp_path / "y.mcap")])
    before = (tmp_path / "x.mcap").read_bytes()
    with pytest.raises(SystemExit):  # a recording there is kept unless --overwrite
        cli_main(["--case", "armature", "--out", str(tmp_path / "x.mcap"), "--duration", "0.5"])
    assert "already exist" in capsys.readouterr().err and (tmp_path / "x.mcap").read_bytes() == before
    with pytest.raises(SystemExit):
        cli_main(["--case", "armature", "--out-dir", str(tmp_path / "x.mcap"), "--duration", "0.5"])
    assert "--out-dir: " in capsys.readouterr().err
    assert cli_main(["--case", "armature", "--out", str(tmp_path / "x.mcap"), "--duration", "0.4",
                     "--overwrite"]) == 0
    assert read_recording(tmp_path / "x.mcap").joint_states.position.shape == (200, J)


# ---------------------------------------------------------------------------------------------
# null: the PD works
# ---------------------------------------------------------------------------------------------


def test_null_stand_tracks_commands():
    s = simulate(stand(excitation=RAMP), 3.0)
    q_cmd = s.commands.position  # 500 Hz commands: one per physics step
    err = s.position - q_cmd
    assert np.sqrt(np.mean(err**2)) < 0.05  # rad; gravity sag and friction with kp = 30
    assert np.all(np.abs(err[300:]) < 0.1)  # after the 0.1 s fade-in, which is fast for a random-phase ramp
    np.testing.assert_array_equal(s.position, s.joint_position)  # no offset, no backlash


def test_null_floor_stands_and_tracks():
    case = dataclasses.replace(get_case("null_floor"), noise=NO_NOISE)
    s = simulate(case, 3.0)
    assert not s.fell and s.min_base_height > 0.2 and s.max_tilt < 0.2
    err = s.position - commanded_position(s)
    assert np.abs(err).max() < 0.25  # stance sag under 12.7 kg with kp = 40
    np.testing.assert_allclose(np.linalg.norm(s.base_quat, axis=1), 1.0, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# each effect against null, analytically
# ---------------------------------------------------------------------------------------------


def test_encoder_offset_shifts_measured_against_true():
    off = 0.04
    s0 = simulate(stand(), 2.0)
    s = simulate(stand([fx("encoder_offset", ["FR_thigh_joint"], {"FR_thigh_joint": off})]), 2.0)
    k = j("FR_thigh_joint")
    # measured = true + offset, exactly
    np.testing.assert_allclose(s.position[:, k] - s.joint_position[:, k], off, atol=1e-12)
    # the PD holds the *measured* angle at the command, so the true joint sits ~offset away
    late = slice(500, None)
    assert np.mean(s.position[late, k]) == pytest.approx(np.mean(s0.position[late, k]), abs=3e-3)
    shift = np.mean(s.joint_position[late, k] - s0.joint_position[late, k])
    assert shift == pytest.approx(-off, abs=3e-3)
    other_legs = [i for i in range(J) if not JOINT_NAMES[i].startswith("FR")]
    np.testing.assert_allclose(s.position[:, other_legs], s0.position[:, other_legs], atol=1e-12)


def test_motor_strength_scales_recorded_effort(tmp_path):
    ratio = 0.8
    case = stand([fx("motor_strength", ["FL_thigh_joint"], {"FL_thigh_joint": ratio})], excitation=CHIRP)
    rec = read_recording(generate(case, tmp_path / "m.mcap", 2.0)["path"], joint_names=list(JOINT_NAMES))
    qc, qdc, ff, kp, kd = held_commands(rec)
    js = rec.joint_states
    pd = np.clip(kp * (qc - js.position) + kd * (qdc - js.velocity) + ff, -35.55, 35.55)
    k = j("FL_thigh_joint")
    np.testing.assert_allclose(js.effort[:, k], ratio * pd[:, k], atol=1e-9)
    others = [i for i in range(J) if i != k]
    np.testing.assert_allclose(js.effort[:, others], pd[:, others], atol=1e-9)
    assert np.abs(js.effort[:, k]).max() > 1.0  # the check is not vacuous


def test_pd_gain_scale_changes_effective_gains(tmp_path):
    exc = dataclasses.replace(CHIRP, tau_ff_amplitude=1.5)
    case = stand([fx("pd_gain_scale", [], {"kp": 0.8, "kd": 1.2})], excitation=exc)
    rec = read_recording(generate(case, tmp_path / "g.mcap", 2.0)["path"], joint_names=list(JOINT_NAMES))
    qc, qdc, ff, kp, kd = held_commands(rec)
    js = rec.joint_states
    scaled = 0.8 * kp * (qc - js.position) + 1.2 * kd * (qdc - js.velocity) + ff  # ff is not scaled
    np.testing.assert_allclose(js.effort, scaled, atol=1e-9)
    nominal = kp * (qc - js.position) + kd * (qdc - js.velocity) + ff
    assert np.sqrt(np.mean((js.effort - nominal) ** 2)) > 0.05


def test_latency_delays_the_response_by_the_latency():
    lat = 0.01
    s0 = simulate(stand(excitation=STEPS), 3.0)
    s = simulate(stand([fx("actuator_latency", [], {"latency": lat})], excitation=STEPS), 3.0)
    for k in (j("FR_calf_joint"), j("RL_thigh_joint"), j("FL_hip_joint")):
        a = s0.velocity[:, k] - s0.velocity[:, k].mean()
        b = s.velocity[:, k] - s.velocity[:, k].mean()
        lags = np.arange(-10, 30)
        xc = [np.mean(a[max(0, -L) : len(a) - max(0, L)] * b[max(0, L) : len(b) - max(0, -L)]) for L in lags]
        lag_s = lags[int(np.argmax(xc))] * TIMESTEP
        assert abs(lag_s - lat) <= TIMESTEP
    # time invariance: the delayed response is the null one shifted (both start settled at rest)
    n = int(round(lat / TIMESTEP))
    np.testing.assert_allclose(s.position[n:], s0.position[:-n], atol=2e-4)


def test_latency_on_one_joint_only():
    s0 = simulate(stand(excitation=STEPS), 1.5)
    s = simulate(
        stand([fx("actuator_latency", ["RL_calf_joint"], {"latency": 0.006})], excitation=STEPS), 1.5
    )
    k = j("RL_calf_joint")
    n = 3  # 6 ms = 3 physics steps
    # the affected leg lags; legs of other hips are untouched (their dynamics are independent on the stand)
    np.testing.assert_allclose(s.position[n:, k], s0.position[:-n, k], atol=5e-3)
    assert np.abs(s.position[:, k] - s0.position[:, k]).max() > 5e-3
    np.testing.assert_allclose(
        s.position[:, : j("RR_hip_joint")], s0.position[:, : j("RR_hip_joint")], atol=1e-12
    )


def test_coulomb_friction_raises_ramp_tracking_error():
    k = j("FR_calf_joint")
    only_knee = dataclasses.replace(RAMP, joints=("FR_calf_joint",))
    s0 = simulate(stand(excitation=only_knee), 4.0)
    s = simulate(
        stand([fx("coulomb_friction", ["FR_calf_joint"], {"FR_calf_joint": 0.9})], excitation=only_knee), 4.0
    )
    cmd = s.commands.position[:, k]
    qd_cmd = s.commands.velocity[:, k]
    moving = (np.abs(qd_cmd) > 0.1) & (np.arange(len(cmd)) > 100)
    # the velocity-feedforward ramp's steady error: (friction + damping*v) / kp plus gravity sag;
    # friction's part flips with the direction of motion, so compare the direction-signed error.
    e0 = np.mean((cmd - s0.position[:, k])[moving] * np.sign(qd_cmd[moving]))
    e1 = np.mean((cmd - s.position[:, k])[moving] * np.sign(qd_cmd[moving]))
    assert e1 - e0 == pytest.approx((0.9 - 0.2) / 30.0, rel=0.3)


def test_viscous_damping_and_armature_change_fast_motion():
    k = j("FL_calf_joint")
    s0 = simulate(stand(excitation=CHIRP), 2.0)
    low = simulate(
        stand([fx("viscous_damping", ["FL_calf_joint"], {"FL_calf_joint": 0.6})], excitation=CHIRP), 2.0
    )
    heavy = simulate(
        stand([fx("armature", ["FL_calf_joint"], {"FL_calf_joint": 0.03})], excitation=CHIRP), 2.0
    )
    err = lambda s: np.sqrt(np.mean((s.commands.position[:, k] - s.position[:, k]) ** 2))
    # less damping: the knee tracks the fast chirp better and needs less torque
    assert err(low) < err(s0)
    assert np.mean(np.abs(low.effort[:, k])) < np.mean(np.abs(s0.effort[:, k]))
    # more rotor inertia: worse tracking of the same chirp
    assert err(heavy) > err(s0)


def test_backlash_play():
    b = 0.03
    k = j("RL_thigh_joint")
    s0 = simulate(stand(excitation=CHIRP), 3.0)
    s = simulate(stand([fx("backlash", ["RL_thigh_joint"], {"RL_thigh_joint": b})], excitation=CHIRP), 3.0)
    slack = s.position[:, k] - s.joint_position[:, k]
    assert np.all(np.abs(slack) <= b / 2 + 1e-12)
    tau = s.effort[:, k]
    # engaged: torque pushes the slack's way; free: no torque
    loaded = np.abs(tau) > 0.5
    assert np.all(np.sign(tau[loaded]) == np.sign(slack[loaded]))
    assert np.all(np.isclose(np.abs(slack[loaded]), b / 2, atol=1e-12))
    free = np.abs(slack) < b / 2 - 1e-9
    assert free.mean() > 0.02 and np.all(tau[free] == 0.0)
    # the slack crosses the band at torque reversals, both ways
    assert slack.min() == pytest.approx(-b / 2) and slack.max() == pytest.approx(b / 2)
    assert np.sqrt(np.mean((s.position[:, k] - s0.position[:, k]) ** 2)) > 2e-3
    others = [i for i in range(J) if JOINT_NAMES[i][:2] != "RL"]
    np.testing.assert_allclose(s.position[:, others], s0.position[:, others], atol=1e-12)


def test_torque_speed_limit_bounds_effort():
    knees = ("FR_calf_joint", "FL_calf_joint", "RR_calf_joint", "RL_calf_joint")
    fast = get_case("torque_speed_limit").excitation
    fast = dataclasses.replace(fast, segments=(Segment("sine", 3.0, amplitude=1.3, f_min=2.5, f_max=3.0),))
    eff = [
        fx(
            "torque_speed_limit",
            list(knees),
            {n: {"stall_torque": 23.7, "no_load_speed": 15.0} for n in knees},
        )
    ]
    s0 = simulate(stand(excitation=fast), 3.0)
    s = simulate(stand(eff, excitation=fast), 3.0)
    ks = [j(n) for n in knees]
    limit = 23.7 * np.maximum(1 - np.abs(s.velocity[:, ks]) / 15.0, 0.0)
    assert np.all(np.abs(s.effort[:, ks]) <= limit + 1e-9)
    assert np.mean(np.isclose(np.abs(s.effort[:, ks]), limit)) > 0.05  # it binds
    assert np.abs(s.velocity[:, ks]).max() < np.abs(s0.velocity[:, ks]).max()  # the knees get slower
    assert np.any(
        np.abs(s0.effort[:, ks]) > 23.7 * np.maximum(1 - np.abs(s0.velocity[:, ks]) / 15.0, 0) + 1.0
    )


def test_payload_loads_the_legs():
    case0 = dataclasses.replace(
        get_case("null_floor"), noise=NO_NOISE, excitation=dataclasses.replace(HOLD, kp=40.0, kd=1.0)
    )
    case1 = dataclasses.replace(case0, effects=(fx("payload", [], {"mass": 1.5, "com": [0.05, 0.0, 0.02]}),))
    s0, s1 = simulate(case0, 1.0), simulate(case1, 1.0)
    knees = [j(n) for n in JOINT_NAMES if n.endswith("calf_joint")]
    w0 = np.abs(s0.effort[:, knees]).sum(1).mean()
    w1 = np.abs(s1.effort[:, knees]).sum(1).mean()
    assert w1 / w0 == pytest.approx((12.743 + 1.5) / 12.743, abs=0.05)  # knee torque ~ weight
    assert s1.base_position[:, 2].mean() < s0.base_position[:, 2].mean()  # more sag
    front = [j("FR_calf_joint"), j("FL_calf_joint")]
    share = lambda s: np.abs(s.effort[:, front]).sum(1).mean() / np.abs(s.effort[:, knees]).sum(1).mean()
    assert share(s1) > share(s0)  # COM moved forward: the front legs carry more


def test_foot_friction_lets_splayed_feet_slide():
    splay = Excitation(
        segments=(Segment("hold", 0.5), Segment("splay", 3.0)), command_rate_hz=200, kp=40.0, kd=1.0
    )
    case0 = dataclasses.replace(get_case("null_floor"), noise=NO_NOISE, excitation=splay)
    case1 = dataclasses.replace(case0, effects=(fx("foot_friction", [], {"mu": 0.35}),))
    s0, s1 = simulate(case0, 3.5), simulate(case1, 3.5)
    assert not s1.fell
    hips = [j(n) for n in JOINT_NAMES if n.endswith("hip_joint")]
    q_cmd = commanded_position(s0)
    err = lambda s: np.sqrt(np.mean((q_cmd[:, hips] - s.position[:, hips]) ** 2))
    torque = lambda s: np.sqrt(np.mean(s.effort[:, hips] ** 2))
    # slippery feet give way: the abductions follow their commands with less torque
    assert err(s1) < 0.9 * err(s0)
    assert torque(s1) < 0.9 * torque(s0)


def test_all_cases_build_and_run_briefly():
    for case in CASES.values():
        s = simulate(case, 0.2)
        assert np.isfinite(s.position).all() and not s.fell
        assert s.commands.position.shape[1] == J
        np.testing.assert_array_less(np.abs(s.commands.position - DEFAULT_POSE).max(), 1.5)


def test_concealed_physics_laws():
    """The open-world effects' joint torques follow their laws, on their joints only."""
    q, qd, tau = np.full(J, 0.5), np.full(J, -2.0), np.full(J, -3.0)
    k = JOINT_NAMES.index("FR_calf_joint")
    cases = [("velocity_squared_drag", {"drag": 0.06}, 0.06 * 4.0),
             ("cable_spring", {"stiffness": 4.0, "rest_angle": 0.4}, -4.0 * 0.1),
             ("cogging_torque", {"amplitude": 0.8, "period": 0.3}, -0.8 * math.sin(2 * math.pi * 0.5 / 0.3)),
             ("load_friction", {"coefficient": 0.15}, 0.15 * 3.0)]
    for typ, p, expected in cases:
        e = effect_from_dict({"type": typ, "joints": ["FR_calf_joint"], "params": {"FR_calf_joint": p}})
        t = external_joint_torque([e], q, qd, tau)
        assert t[k] == pytest.approx(expected) and np.count_nonzero(t) == 1


def test_quadratic_drag_slows_the_knee():
    """The drag acts on the joint besides the motor: the knee moves differently and slower."""
    case = get_case("open_quadratic_drag")
    k = JOINT_NAMES.index("FR_calf_joint")
    a, b = simulate(case, 3.0), simulate(dataclasses.replace(case, effects=()), 3.0)
    assert np.abs(a.position[:, k] - b.position[:, k]).max() > 0.005
    assert np.abs(a.velocity[:, k]).mean() < np.abs(b.velocity[:, k]).mean()
    other = JOINT_NAMES.index("FL_calf_joint")
    assert np.abs(a.position[:, other] - b.position[:, other]).max() < 1e-6
