"""The compiled RK4 step against propagator.rk4_step (plain Python floats), bit for bit."""

import numpy as np
import pytest

from rpo.blocks.constants import J2, MU, R_E
from rpo.blocks.dynamics.attitude import inertia_tuples
from rpo.blocks.dynamics.block import DynamicsBlock, kernels
from rpo.blocks.dynamics.propagator import Model, rk4_step

K = kernels()


def _model(j2_on):
    I_T, I_T_inv = inertia_tuples(np.array([1300.0, 20.0, -5.0, 20.0, 1700.0, 3.0, -5.0, 3.0, 2000.0]))
    I_C, I_C_inv = inertia_tuples(np.diag([0.040, 0.035, 0.045]).ravel())
    m = Model(j2_on, 1.0 / 3.59, I_T, I_T_inv, I_C, I_C_inv)
    prm = np.array((MU, J2, R_E, float(j2_on), m.inv_mass_C, *I_T, *I_T_inv, *I_C, *I_C_inv))
    return m, prm


@pytest.mark.parametrize("j2_on", [True, False])
def test_rk4_step_same_bits_as_python(j2_on):
    m, prm = _model(j2_on)
    rng = np.random.default_rng(7)
    for _ in range(200):
        x = np.concatenate((rng.normal(0, 1, 3) * 4e6 + [6.9e6, 0, 0], rng.normal(0, 1, 3) * 7e3,
                            rng.normal(0, 20, 3), rng.normal(0, 0.05, 3), rng.normal(size=4), rng.normal(0, 0.05, 3),
                            rng.normal(size=4), rng.normal(0, 0.1, 3), rng.normal(0, 0.01, 3)))
        F, tau = rng.normal(0, 0.05, 3), rng.normal(0, 2e-3, 3)
        h = float(rng.uniform(0.01, 1.0))
        want = rk4_step(tuple(x.tolist()), h, m, tuple(F.tolist()), tuple(tau.tolist()))
        got = K.rk4_step(x, h, prm, F, tau)
        np.testing.assert_array_equal(got.view(np.uint64), np.array(want).view(np.uint64))


def test_block_uses_the_kernel_and_stays_on_orbit():
    b = DynamicsBlock({})
    b.initialize(0.0, {})
    r0 = np.linalg.norm(b.r_T_I)
    for i in range(100):
        b.step(0.1 * i, 0.1, {"F_C": np.zeros(3), "T_C": np.zeros(3)})
    assert abs(np.linalg.norm(b.r_T_I) - r0) < 50.0  # near-circular orbit: |r| moves little in 10 s
    assert b._k is K


@pytest.mark.parametrize("params", [{}, {"j2_on": True, "gyro_sigma": 1e-4}])
def test_outputs_same_bits_as_python(params):
    a, b = DynamicsBlock(params), DynamicsBlock(params)  # same seeds: the same gyro samples
    a.initialize(0.0, {})
    b.initialize(0.0, {})
    rng = np.random.default_rng(4)
    for i in range(300):
        u = {"F_C": rng.normal(0, 0.05, 3), "T_C": rng.normal(0, 2e-3, 3)}
        a.step(0.1 * i, 0.1, u)
        b.step(0.1 * i, 0.1, u)
        F, tau = (0.01, -0.02, 0.0), (1e-4, 0.0, -2e-4)
        got, want = a._outputs(F, tau), b._outputs_python(F, tau)
        assert got.keys() == want.keys()
        for name in got:
            np.testing.assert_array_equal(got[name].view(np.uint64), want[name].view(np.uint64), err_msg=name)
