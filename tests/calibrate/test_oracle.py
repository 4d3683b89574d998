"""The synthetic robot (tools/calibrate/synth) is the calibrator's independent oracle: its driver
and effects are written apart from the library's (legged_lab.actuators, legged_lab.effects). These
tests check that it stays independent and that both sides implement the same physics: same inputs
give the same torques and the same effect values, within float tolerance."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from legged_lab.actuators import JointActuator, backlash_pd, clip_torque, pd_torque, torque_speed_limit
from legged_lab.effects import (
    EFFECT_TYPES,
    actuator_effects,
    apply_contract,
    nominal_params,
    validate_effects,
)
from tools.calibrate.synth import effects as synth
from tools.calibrate.synth.model import JOINT_NAMES, build_robot

ROOT = Path(__file__).resolve().parents[2]
NAMES = list(JOINT_NAMES)
ONE_OF_EACH = [
    {"type": "coulomb_friction", "joints": ["FR_calf_joint"], "params": {"FR_calf_joint": 0.9}},
    {"type": "viscous_damping", "joints": ["FL_calf_joint", "RR_hip_joint"],
     "params": {"FL_calf_joint": 0.6, "RR_hip_joint": 1.7}},
    {"type": "armature", "joints": ["RR_calf_joint"], "params": {"RR_calf_joint": 0.03}},
    {"type": "backlash", "joints": ["RL_thigh_joint"], "params": {"RL_thigh_joint": 0.03}},
    {"type": "encoder_offset", "joints": ["FL_calf_joint"], "params": {"FL_calf_joint": -0.04}},
    {"type": "motor_strength", "joints": ["FL_thigh_joint"], "params": {"FL_thigh_joint": 0.8}},
    {"type": "torque_speed_limit", "joints": ["FR_calf_joint"],
     "params": {"FR_calf_joint": {"stall_torque": 23.7, "no_load_speed": 15.0}}},
    {"type": "actuator_latency", "joints": ["RL_calf_joint"], "params": {"latency": 0.008}},
    {"type": "pd_gain_scale", "joints": [], "params": {"kp": 0.8, "kd": 1.2}},
    {"type": "payload", "joints": [], "params": {"mass": 1.5, "com": [0.05, 0.0, 0.02]}},
    {"type": "foot_friction", "joints": [], "params": {"mu": 0.35}},
]


def test_synth_imports_neither_the_actuators_nor_the_catalogue():
    """Importing and running the generator loads no library physics (a fresh interpreter)."""
    code = ("import sys; import tools.calibrate.synth as s; s.simulate(s.get_case('null'), 0.05, 0); "
            "bad = [m for m in sys.modules if m.startswith(('legged_lab.actuators', 'legged_lab.effects', "
            "'legged_lab.calibration', 'legged_lab.sim', 'legged_lab.envs')) or "
            "(m.startswith('tools.calibrate.') and not m.startswith('tools.calibrate.synth'))]; print(bad)")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]", r.stdout


def test_effect_tables_agree():
    """Both know the contract's effect types, split the same way into per-joint and global, and
    accept the same valid effects."""
    assert list(synth.EFFECT_TYPES) == list(EFFECT_TYPES)
    for name, cls in synth.EFFECT_TYPES.items():
        assert cls.per_joint == EFFECT_TYPES[name].per_joint, name
    assert sorted(e["type"] for e in ONE_OF_EACH) == sorted(EFFECT_TYPES)
    for e in validate_effects(ONE_OF_EACH, NAMES):
        assert synth.effect_from_dict(e).to_dict() == e


def test_driver_effects_agree_with_the_actuator_effects():
    """The same contract effects give the synth driver and the training actuator the same values."""
    effects = validate_effects(ONE_OF_EACH, NAMES)
    robot = build_robot("fixed_base")
    dp = synth.driver_params([synth.effect_from_dict(e) for e in effects], robot)
    act = actuator_effects(effects, NAMES, dt=0.002)
    given = lambda key, nominal: np.where(np.isnan(act[key]), nominal, act[key])
    np.testing.assert_array_equal(given("backlash", 0.0), dp.backlash)
    np.testing.assert_array_equal(given("encoder_offset", 0.0), dp.encoder_offset)
    np.testing.assert_array_equal(given("motor_strength", 1.0), dp.strength)
    np.testing.assert_array_equal(given("stall_torque", np.inf), dp.stall_torque)
    np.testing.assert_array_equal(given("no_load_speed", np.inf), dp.no_load_speed)
    np.testing.assert_allclose(np.array(act["delay_steps"]) * 0.002, dp.latency, atol=1e-12)
    assert (act["kp_scale"], act["kd_scale"]) == (dp.kp_ratio, dp.kd_ratio)


def test_model_effects_agree_with_the_catalogue():
    """Joint friction, damping, armature, foot friction and the payload's mass and COM: the synth's
    edited model against the catalogue's ``ModelParams`` and payload formula."""
    from legged_lab.effects import payload_inertial

    effects = validate_effects(ONE_OF_EACH, NAMES)
    nominal = build_robot("floating_base")
    robot = build_robot("floating_base", [synth.effect_from_dict(e) for e in effects])
    m0, m = nominal.model, robot.model

    class _Robot:  # what nominal_params reads
        joint_names = NAMES
        per_joint = staticmethod(lambda v, name: list(nominal.torque_limit))
        torque_limit = None

    mp = apply_contract(nominal_params(m0, _Robot, nominal.dof_adr), effects, NAMES, dt=0.002)
    np.testing.assert_allclose(m.dof_frictionloss[robot.dof_adr], mp.frictionloss)
    np.testing.assert_allclose(m.dof_damping[robot.dof_adr], mp.damping)
    np.testing.assert_allclose(m.dof_armature[robot.dof_adr], mp.armature)
    np.testing.assert_allclose(m.geom_friction[robot.foot_geoms, 0], mp.foot_mu)
    b, p = nominal.trunk_body, m.body("payload").id
    mass, ipos, _ = payload_inertial(m0.body_mass[b], m0.body_ipos[b], m0.body_iquat[b], m0.body_inertia[b],
                                     mp.payload_mass, mp.payload_com)
    assert m.body_mass[b] + m.body_mass[p] == pytest.approx(mass)
    com = (m.body_mass[b] * m.body_ipos[b] + m.body_mass[p] * m.body_pos[p]) / (m.body_mass[b] + m.body_mass[p])
    np.testing.assert_allclose(com, ipos, atol=1e-12)


@pytest.mark.parametrize("case", ["strength", "torque_speed"])
def test_driver_torque_agrees_with_the_joint_actuator(case):
    """PD with gain scale and encoder offset, torque limit, then motor strength (no torque-speed
    line) or the torque-speed line (full strength): the synth driver's chain of functions against
    ``JointActuator.compute``, on random states."""
    rng = np.random.default_rng(1)
    n, J = 500, 12
    limit = np.tile([23.7, 23.7, 35.55], 4)
    q, qd = rng.normal(0, 0.5, (n, J)), rng.normal(0, 8.0, (n, J))
    q_cmd, qd_cmd, ff = q + rng.normal(0, 0.3, (n, J)), rng.normal(0, 2.0, (n, J)), rng.normal(0, 2.0, (n, J))
    kp, kd = rng.uniform(5, 80, (n, J)), rng.uniform(0.2, 3.0, (n, J))
    offset = rng.normal(0, 0.05, (n, J))
    kp_ratio, kd_ratio = 0.8, 1.3
    strength = rng.uniform(0.5, 1.3, (n, J)) if case == "strength" else np.ones((n, J))
    stall = rng.uniform(10, 40, (n, J)) if case == "torque_speed" else np.full((n, J), np.inf)
    no_load = rng.uniform(6, 30, (n, J)) if case == "torque_speed" else np.full((n, J), np.inf)

    kp_e, kd_e = synth.scale_gains(kp, kd, kp_ratio, kd_ratio)
    q_meas = synth.measured_position(q, offset)
    unclipped = strength * synth.pd_torque(q_cmd, qd_cmd, ff, kp_e, kd_e, q_meas, qd, np.inf)
    tau = synth.pd_torque(q_cmd, qd_cmd, ff, kp_e, kd_e, q_meas, qd, limit)
    tau = synth.torque_speed_clip(synth.motor_strength(tau, strength), qd, stall, no_load)

    T = lambda a: torch.as_tensor(a, dtype=torch.float32)
    act = JointActuator(n, J, "cpu", kp=0.0, kd=0.0, torque_limit=T(limit))
    act.params["stall_torque"].copy_(T(np.where(np.isinf(stall), limit, stall)))
    act.params["no_load_speed"].copy_(T(no_load))
    act.params["motor_strength"].copy_(T(strength))
    act.params["encoder_offset"].copy_(T(offset))
    act.params["kp_scale"].fill_(kp_ratio)
    act.params["kd_scale"].fill_(kd_ratio)
    act.set_command(T(q_cmd), T(qd_cmd), T(ff), T(kp), T(kd))
    lib = act.compute(T(q), T(qd)).double().numpy()
    assert (np.abs(unclipped) > np.abs(tau) + 1e-6).mean() > 0.05  # the limits are exercised
    np.testing.assert_allclose(lib, tau, rtol=1e-4, atol=2e-3)
    # the numpy path of the library's laws gives the oracle's torque to round-off
    ref = clip_torque(pd_torque(q_cmd, q + offset, qd, kp_e, kd_e, qd_cmd, ff), limit) * strength
    np.testing.assert_allclose(clip_torque(ref, torque_speed_limit(qd, stall, no_load)), tau, rtol=1e-12, atol=1e-12)


def test_backlash_agrees_with_the_library():
    """The training actuator's backlash (legged_lab.actuators.backlash, torch) and the synth's
    (numpy); on random states (engaged on either stop, free in the band, no band) they agree on the
    transmitted torque, the motor-side velocity and the slack after the step."""
    rng = np.random.default_rng(0)
    n, dt = 4000, 0.002
    width = rng.choice([0.0, 0.02, 0.05], n)
    half = width / 2
    slack = np.where(rng.random(n) < 0.5, rng.choice([-1.0, 1.0], n) * half, rng.uniform(-1, 1, n) * half)
    q, qd = rng.normal(0, 0.5, n), rng.normal(0, 2.0, n)
    q_cmd, qd_cmd, ff = q + rng.normal(0, 0.05, n), rng.normal(0, 1.0, n), rng.normal(0, 1.0, n)
    kp, kd = rng.uniform(5, 60, n), rng.uniform(0.2, 3.0, n)
    tau0 = kp * (q_cmd - q - slack) + kd * (qd_cmd - qd) + ff
    engaged, sdot, s_next = synth.backlash_step(slack, tau0, kp, kd, width, dt)
    T = lambda a: torch.tensor(a, dtype=torch.float64)  # a copy: the slack is updated in place
    s_t = T(slack)
    tau, q_motor, qd_motor = backlash_pd(T(q), T(qd), T(q_cmd), T(qd_cmd), T(ff), T(kp), T(kd), T(width), s_t, dt)
    assert engaged.mean() > 0.3 and (~engaged).mean() > 0.2  # both regimes are exercised
    np.testing.assert_allclose(tau.numpy(), np.where(engaged, tau0, 0.0), atol=1e-9)
    np.testing.assert_allclose(q_motor.numpy(), q + slack, atol=1e-12)
    np.testing.assert_allclose(qd_motor.numpy(), qd + sdot, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(s_t.numpy(), s_next, rtol=1e-7, atol=1e-10)
