import math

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


def test_backlash_dead_band():
    width = torch.tensor([0.1])
    kp, kd = torch.tensor([10.0]), torch.tensor([0.0])
    zero = torch.zeros(1)
    # Inside the band: nothing transmitted.
    tau, _ = backlash_pd(zero, zero, torch.tensor([0.04]), zero, zero, kp, kd, width)
    assert tau.item() == 0.0
    # Outside it: the PD acts on the error minus half the band.
    tau, q_motor = backlash_pd(zero, zero, torch.tensor([0.2]), zero, zero, kp, kd, width)
    assert abs(tau.item() - 10 * 0.15) < 1e-6 and abs(q_motor.item() - 0.05) < 1e-7
    tau, _ = backlash_pd(zero, zero, torch.tensor([-0.2]), zero, zero, kp, kd, width)
    assert abs(tau.item() + 10 * 0.15) < 1e-6
    tau, _ = backlash_pd(zero, zero, torch.tensor([0.2]), zero, zero, kp, kd, torch.zeros(1))
    assert abs(tau.item() - 2.0) < 1e-6
