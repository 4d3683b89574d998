"""Open world: physics outside the effect table is located, modeled by a discovered torque
correction that training loads like any other effect, and nothing is discovered in a clean log."""

import numpy as np
import pytest
import torch

from legged_lab.actuators import JointActuator
from legged_lab.calibration import CalibrationError, apply_actuator_effects, validate_effects
from tools.calibrate.diagnose import Calibrator, Options, calibrate
from tools.calibrate.discover import fit_sparse_law
from tools.calibrate.metrics import excess, gap2
from tools.calibrate.robot import load_robot

SMALL = dict(seg_len=250, n_fit_segments=8, n_screen_segments=4, n_cma_segments=4, n_holdout_segments=10,
             cma_popsize=6, cma_maxiter=5, top_candidates=1, max_effects=1, chunk=32, floating_scale=1.0)
NAMES = load_robot("go1").joint_names


def test_quadratic_drag_outside_the_table_is_discovered(synth_case):
    """A knee drag -0.06 N·m·s²/rad² * qd|qd| (no table type has it): the library accepts nothing,
    the remaining gap is located on that knee, and the discovered law is the drag within 15 %."""
    case = synth_case("open_quadratic_drag", 10.0)
    d = calibrate(case["fit"], case["holdout"], None, Options(**SMALL), log=lambda m: None).diagnosis
    assert d["unexplained_by_library"][0]["joint"] == "FR_calf_joint"
    assert {r["joint"] for r in d["unexplained_by_library"]} == {"FR_calf_joint"}
    assert "qd * |qd|" in d["unexplained_by_library"][0]["signature"]
    (e,) = d["effects"]
    assert e["type"] == "quadratic_drag" and e["discovered"] and e["joints"] == ["FR_calf_joint"]
    assert e["params"]["FR_calf_joint"]["quadratic_drag_Nms2_per_rad2"] == pytest.approx(-0.06, rel=0.15)
    assert e["holdout_improvement"] > 0.5 and e["holdout_improvement_beyond_others"] > 0.5
    assert d["metric"]["calibrated"]["holdout"] < 0.5 * d["metric"]["nominal"]["holdout"]
    assert d["unexplained"] == [] and d["format_version"] == "1.1"
    validate_effects([{k: e[k] for k in ("type", "joints", "params")}], NAMES)


def test_null_recording_discovers_nothing(synth_case):
    """On a clean log no joint's torque residual has a law, and a forced discovery adds nothing."""
    case = synth_case("null", 10.0)
    cal = Calibrator(case["fit"], case["holdout"], None, Options(**SMALL), log=lambda m: None)
    (ssr_hold,) = cal.evaluate([cal.nominal], cal.real_hold)
    e_nh = excess(ssr_hold, cal.real_hold)
    rejected: list = []
    found, model = cal._discover(cal.nominal, ssr_hold, gap2(e_nh), e_nh, 1.0, [], rejected, force=True)
    assert found == [] and model is cal.nominal and cal.unexplained_by_library == []
    samples = cal._discovery.samples(cal.nominal)
    assert all(fit_sparse_law(samples, j) is None for j in range(cal.J))


DRAG = {"type": "quadratic_drag", "joints": ["FR_calf_joint"],
        "params": {"FR_calf_joint": {"quadratic_drag_Nms2_per_rad2": -0.06, "stiffness_Nm_per_rad": -2.0,
                                     "position_reference_rad": -1.8}}}


def test_training_loads_a_discovered_effect_into_the_actuator():
    """The joint torque is the motor's plus the law; the motor torque (the logged effort) is not."""
    (eff,) = validate_effects([DRAG], NAMES)
    act = JointActuator(2, 12, "cpu", 30.0, 0.8, 35.0)
    apply_actuator_effects(act, [eff], NAMES)
    q = torch.full((2, 12), -1.5)
    qd = torch.full((2, 12), 3.0)
    tau = act.compute(q, qd)
    k = NAMES.index("FR_calf_joint")
    extra = -0.06 * 9.0 - 2.0 * (-1.5 + 1.8)
    assert torch.allclose(tau[:, k] - act.tau[:, k], torch.tensor(extra), atol=1e-5)
    others = [j for j in range(12) if j != k]
    assert torch.equal(tau[:, others], act.tau[:, others])


@pytest.mark.parametrize("params, needle", [
    ({"FR_calf_joint": {"drag_per_furlong": 1.0}}, "unknown effect 'quadratic_drag'"),
    ({"FR_calf_joint": {"bias_Nm": float("nan")}}, "params.FR_calf_joint.bias_Nm: expected a finite number"),
    ({"FL_calf_joint": {"bias_Nm": 1.0}}, "must be the joints"),
])
def test_bad_discovered_effect_is_a_clear_error(params, needle):
    with pytest.raises(CalibrationError, match=None) as err:
        validate_effects([{**DRAG, "params": params}], NAMES)
    assert needle in str(err.value)


def test_two_effects_each_add_beyond_the_other(synth_case):
    """Dry friction on one knee (a table effect) and a quadratic drag on another (outside the
    table): both are found, each on its own knee, and each adds holdout improvement of its own."""
    case = synth_case("compound_friction_drag", 10.0)
    opts = Options(**{**SMALL, "max_effects": 2})
    d = calibrate(case["fit"], case["holdout"], None, opts, log=lambda m: None).diagnosis
    got = {e["type"]: e for e in d["effects"]}
    assert set(got) == {"coulomb_friction", "quadratic_drag"}, (d["effects"], d["rejected"])
    assert got["coulomb_friction"]["params"]["RL_calf_joint"] == pytest.approx(1.0, rel=0.2)
    assert got["quadratic_drag"]["params"]["FR_calf_joint"]["quadratic_drag_Nms2_per_rad2"] == pytest.approx(
        -0.06, rel=0.2)
    assert all(e["holdout_improvement_beyond_others"] > 0.1 for e in d["effects"])
    assert d["metric"]["calibrated"]["holdout"] < 0.5 * d["metric"]["nominal"]["holdout"]


def test_a_position_term_and_a_constant_are_reported_as_one_spring():
    """k (q - q_ref) + b is the spring k (q - (q_ref - b / k)): same torque, one rest angle."""
    from legged_lab.effects import N_TERMS, TERM_KEYS, correction_features
    from tools.calibrate.openworld import spring_form

    coef = np.zeros(N_TERMS)
    coef[TERM_KEYS.index("stiffness_Nm_per_rad")], coef[TERM_KEYS.index("bias_Nm")] = -4.0, -2.0
    p = spring_form(coef, 0.9)
    assert p == {"stiffness_Nm_per_rad": -4.0, "position_reference_rad": pytest.approx(0.4)}
    q, qd, tau = np.linspace(-1, 2, 7), np.zeros(7), np.zeros(7)
    direct = correction_features(q - 0.9, qd, tau) @ coef
    assert np.allclose(direct, -4.0 * (q - p["position_reference_rad"]))


def test_a_one_parameter_effect_on_several_joints_also_competes_as_a_group():
    """Four knees fitted alike become one candidate at their median, charged one parameter."""
    from tools.calibrate.diagnose import Candidate

    knees = [2, 5, 8, 11]
    c = Candidate("motor_strength", knees, np.full(4, 0.8), 1.0, values=np.array([0.78, 0.8, 0.81, 0.83]))
    g = Calibrator._group_of(c)
    assert g.shared and g.joints == knees and np.allclose(g.values, 0.805)
    assert Calibrator._n_params(g) == 1 and Calibrator._n_params(c) == 4
    two = Candidate("torque_speed_limit", knees[:2], np.ones(4), 1.0, values=np.ones(4))
    assert Calibrator._group_of(two) is None
    assert Calibrator._group_of(Candidate("motor_strength", [2], np.ones(1), 1.0, values=np.ones(1))) is None


def test_a_joint_goes_to_the_type_that_explains_it_best():
    """Screening ranks a hip with a damping fault alike with four weak knee motors for a motor
    strength; the hip stays with the damping, which explains more of its gap."""
    deltas = {"motor_strength": np.array([3.0, 0, 5.0, 0, 0, 5.1, 0, 0, 4.9, 0, 0, 5.0]),
              "viscous_damping": np.array([9.0, 0, 1.0, 0, 0, 1.0, 0, 0, 1.0, 0, 0, 1.0])}
    assert Calibrator._own_joints("motor_strength", [0, 2, 5, 8, 11], deltas) == [2, 5, 8, 11]
    assert Calibrator._own_joints("viscous_damping", [0, 2], deltas) == [0]
    assert Calibrator._own_joints("viscous_damping", [2, 5], deltas) == [2, 5]  # none left: unchanged
