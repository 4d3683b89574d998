import math

import pytest
import torch

from legged_lab.actuators import (
    DelayBuffer,
    JointActuator,
    backlash_pd,
    clip_torque,
    pd_torque,
    torque_speed_limit,
)


def test_pd_law():
    tau = pd_torque(torch.tensor([1.0]), torch.tensor([0.25]), torch.tensor([2.0]), 20.0, 0.5,
                    qd_target=torch.tensor([1.0]), tau_ff=0.3)
    assert torch.allclose(tau, torch.tensor([20 * 0.75 + 0.5 * (1.0 - 2.0) + 0.3]))


def test_pd_step_response_matches_analytic_second_order():
    """A unit inertia under PD: q(t) of the damped oscillator, integrated finely."""
    kp, kd, inertia, dt = 25.0, 2.0, 1.0, 1e-4
    act = JointActuator(1, 1, "cpu", kp=kp, kd=kd, torque_limit=1e9)
    act.set_command(torch.ones(1, 1))
    q = torch.zeros(1, 1, dtype=torch.float64)
    qd = torch.zeros(1, 1, dtype=torch.float64)
    t_end = 1.0
    for _ in range(int(t_end / dt)):
        tau = act.compute(q.float(), qd.float()).double()
        qd = qd + dt * tau / inertia  # semi-implicit Euler
        q = q + dt * qd
    wn, zeta = math.sqrt(kp / inertia), kd / (2 * math.sqrt(kp * inertia))
    wd = wn * math.sqrt(1 - zeta**2)
    expected = 1 - math.exp(-zeta * wn * t_end) * (math.cos(wd * t_end) + zeta / math.sqrt(1 - zeta**2) * math.sin(wd * t_end))
    assert abs(q.item() - expected) < 2e-3


def test_torque_speed_line_and_clipping():
    qd = torch.tensor([0.0, 10.0, 20.0, 30.0, -10.0])
    limit = torque_speed_limit(qd, torch.tensor(24.0), torch.tensor(20.0))
    assert torch.allclose(limit, torch.tensor([24.0, 12.0, 0.0, 0.0, 12.0]))
    assert torch.allclose(clip_torque(torch.tensor([30.0, -30.0, 5.0]), torch.tensor([12.0, 12.0, 12.0])),
                          torch.tensor([12.0, -12.0, 5.0]))
    act = JointActuator(1, 1, "cpu", kp=100.0, kd=0.0, torque_limit=24.0, no_load_speed=20.0)
    act.set_command(torch.full((1, 1), 10.0))
    assert torch.allclose(act.compute(torch.zeros(1, 1), torch.full((1, 1), 10.0)), torch.tensor([[12.0]]))
    assert torch.allclose(act.compute(torch.zeros(1, 1), torch.zeros(1, 1)), torch.tensor([[24.0]]))


def test_delay_is_exact_in_steps():
    buf = DelayBuffer(num_worlds=3, dim=1, max_delay=5, device="cpu")
    buf.set_delay(torch.tensor([0, 2, 5]))
    buf.reset(torch.ones(3, dtype=torch.bool), torch.zeros(3, 1))
    out = []
    for k in range(1, 10):
        buf.push(torch.full((3, 1), float(k)))
        out.append(buf.read()[:, 0].tolist())
    for k, row in enumerate(out, start=1):
        assert row[0] == k
        assert row[1] == max(k - 2, 0)
        assert row[2] == max(k - 5, 0)


def test_actuator_delay_holds_commands():
    act = JointActuator(1, 1, "cpu", kp=1.0, kd=0.0, torque_limit=100.0, max_delay_steps=3)
    act.delay.set_delay(3)
    taus = []
    for k in range(6):
        act.set_command(torch.full((1, 1), float(k)))
        taus.append(act.compute(torch.zeros(1, 1), torch.zeros(1, 1)).item())
    assert taus == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0]


def test_encoder_offset_motor_strength_and_gain_scale():
    act = JointActuator(1, 2, "cpu", kp=10.0, kd=1.0, torque_limit=100.0)
    act.params["encoder_offset"][:] = torch.tensor([0.1, 0.0])
    act.params["motor_strength"][:] = torch.tensor([1.0, 0.5])
    act.params["kp_scale"][:] = 2.0
    act.set_command(torch.zeros(1, 2))
    tau = act.compute(torch.zeros(1, 2), torch.zeros(1, 2))
    assert torch.allclose(tau, torch.tensor([[-2.0, 0.0]]))
    act.set_command(torch.ones(1, 2))
    tau = act.compute(torch.zeros(1, 2), torch.zeros(1, 2))
    assert torch.allclose(tau, torch.tensor([[2 * 10 * 0.9, 0.5 * 2 * 10 * 1.0]]))


def _bl(q_target, slack, width=0.1, kp=10.0, kd=0.5, dt=0.002, q=0.0, qd=0.0, tau_ff=0.0):
    t = lambda v: torch.tensor([float(v)])
    s = t(slack)
    tau, q_motor, qd_motor = backlash_pd(t(q), t(qd), t(q_target), t(0.0), t(tau_ff), t(kp), t(kd), t(width), s, dt)
    return tau.item(), q_motor.item(), qd_motor.item(), s.item()


def test_backlash_engaged_transmits_pd_of_the_motor_side():
    # slack on the upper stop, PD pushing forward: engaged, the PD acts on the motor angle q + b/2
    tau, q_motor, qd_motor, s = _bl(q_target=0.2, slack=0.05)
    assert tau == pytest.approx(10 * 0.15) and q_motor == pytest.approx(0.05) and qd_motor == 0.0
    assert s == pytest.approx(0.05)
    tau, q_motor, _, s = _bl(q_target=-0.2, slack=-0.05)
    assert tau == pytest.approx(-10 * 0.15) and q_motor == pytest.approx(-0.05) and s == pytest.approx(-0.05)
    # no band: the plain PD law, the slack stays 0
    tau, q_motor, _, s = _bl(q_target=0.2, slack=0.0, width=0.0, qd=1.0)
    assert tau == pytest.approx(10 * 0.2 - 0.5) and q_motor == 0.0 and s == 0.0


def test_backlash_free_rotor_lags_through_the_band():
    kp, kd, dt, b = 10.0, 0.5, 0.002, 0.1
    t = lambda v: torch.tensor([float(v)])
    # on the upper stop the torque reverses: free, nothing transmitted, the rotor moves back
    tau, _, qd_motor, s1 = _bl(q_target=-0.02, slack=0.05, kp=kp, kd=kd, dt=dt)
    tau0 = kp * (-0.02 - 0.05)
    assert tau == 0.0 and qd_motor == pytest.approx(tau0 / kd)
    # one step of the exact first-order lag towards the rest point s + tau0 / kp
    rest = 0.05 + tau0 / kp
    assert s1 == pytest.approx(rest + (0.05 - rest) * math.exp(-kp * dt / kd), rel=1e-5)
    # held there, the slack settles at the rest point q_target (inside the band), never transmitting
    s = t(0.05)
    for _ in range(2000):
        tau, _, _ = backlash_pd(t(0), t(0), t(-0.02), t(0), t(0), t(kp), t(kd), t(b), s, dt)
        assert tau.item() == 0.0
    assert s.item() == pytest.approx(-0.02, abs=1e-5)
    # a command beyond the band: the rotor crosses in the lag's time and engages the lower stop
    engaged_at = None
    s = t(0.05)
    for k in range(2000):
        tau, _, _ = backlash_pd(t(0), t(0), t(-0.2), t(0), t(0), t(kp), t(kd), t(b), s, dt)
        if tau.item() != 0.0:
            engaged_at = k
            break
    # analytic crossing time of s(t) = r + (s0 - r) exp(-t kp / kd), r = s0 + tau0 / kp, to -b/2
    r = 0.05 + (-0.2 - 0.05)
    t_cross = -(kd / kp) * math.log((-b / 2 - r) / (0.05 - r))
    assert engaged_at is not None and abs(engaged_at * dt - t_cross) <= dt
    assert s.item() == pytest.approx(-b / 2) and tau.item() == pytest.approx(kp * (-0.2 + b / 2))


def test_backlash_state_lives_in_the_actuator():
    """JointActuator keeps the slack between physics steps (params["backlash_slack"], updated in
    place), reads the encoder on the motor side and clamps a slack outside a narrowed band."""
    act = JointActuator(1, 1, "cpu", kp=10.0, kd=0.5, torque_limit=30.0)
    act.params["backlash"].fill_(0.1)
    act.params["backlash_slack"].fill_(0.05)
    slack = act.params["backlash_slack"]
    act.set_command(torch.tensor([[-0.2]]))
    zero = torch.zeros(1, 1)
    assert act.compute(zero, zero).item() == 0.0
    assert act.q_measured.item() == pytest.approx(0.05)
    assert act.params["backlash_slack_rate"].item() == pytest.approx(10 * (-0.25) / 0.5)
    assert act.params["backlash_slack"] is slack and slack.item() < 0.05
    for _ in range(200):
        act.compute(zero, zero)
    assert slack.item() == pytest.approx(-0.05)
    assert act.tau.item() == pytest.approx(10 * (-0.15))
    assert act.params["backlash_slack_rate"].item() == 0.0
    act.params["backlash"].fill_(0.04)  # a narrower band: the slack sits on the new stop
    act.compute(zero, zero)
    assert slack.item() == pytest.approx(-0.02) and act.tau.item() == pytest.approx(10 * (-0.18))
