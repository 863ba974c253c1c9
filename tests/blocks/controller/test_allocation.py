"""Six one-sided thrusters: sides, saturation, PWM and minimum impulse bit."""

import numpy as np
import pytest

from rpo.blocks.controller.allocation import ThrusterAllocator


def test_sides_and_exact_force_inside_limits():
    alloc = ThrusterAllocator(F_max=0.1)
    F_thr, F_C = alloc.allocate(np.array([0.05, -0.02, 0.0]), 0.1)
    np.testing.assert_allclose(F_thr, [0.05, 0, 0, 0.02, 0, 0])  # +X fires, -Y fires
    np.testing.assert_allclose(F_C, [0.05, -0.02, 0.0])
    assert np.all(F_thr >= 0.0)


def test_saturation_per_thruster():
    alloc = ThrusterAllocator(F_max=0.1)
    F_thr, F_C = alloc.allocate(np.array([0.3, -0.5, 0.09]), 0.1)
    np.testing.assert_allclose(F_C, [0.1, -0.1, 0.09])
    assert F_thr.max() == pytest.approx(0.1)


def test_min_impulse_bit_pulses_and_mean_force():
    bit, dt, f = 1e-4, 0.1, 3e-4  # request 0.3 bit per step
    alloc = ThrusterAllocator(F_max=0.1, min_impulse=bit)
    J = np.array([alloc.allocate(np.array([f, 0.0, 0.0]), dt)[0][0] * dt for _ in range(1000)])
    fired = J[J > 0]
    assert np.all(fired >= bit - 1e-15)          # never a pulse under one bit
    assert J.sum() == pytest.approx(f * dt * 1000, abs=bit)  # carry: mean force kept to one bit
    assert 0 < fired.size < 1000


def test_pwm_quantum_and_carry_bound():
    alloc = ThrusterAllocator(F_max=0.1, on_quantum=0.01)  # impulses in steps of 1e-3 N s
    rng = np.random.default_rng(3)
    total_req = total_real = 0.0
    for f in rng.uniform(-0.08, 0.08, 300):
        F_thr, F_C = alloc.allocate(np.array([0.0, 0.0, f]), 0.1)
        J = F_thr * 0.1
        np.testing.assert_allclose(J / 1e-3, np.round(J / 1e-3), atol=1e-9)
        assert np.all(np.abs(alloc.carry) <= 1e-3 + 1e-15)
        total_req += f * 0.1
        total_real += F_C[2] * 0.1
    assert abs(total_real - total_req) < 300 * 1e-3  # at most one quantum lost per step


def test_pwm_constant_request_mean_is_exact_to_one_quantum():
    alloc = ThrusterAllocator(F_max=0.1, on_quantum=0.01)
    f, n = 0.0234, 200  # 2.34 quanta per step
    J = sum(alloc.allocate(np.array([f, 0.0, 0.0]), 0.1)[1][0] * 0.1 for _ in range(n))
    assert J == pytest.approx(f * 0.1 * n, abs=1e-3)
