"""The compiled law against sliding_mode's numpy functions, bit for bit."""

import numpy as np
import pytest

from rpo.blocks.controller import sliding_mode as sm
from rpo.blocks.controller.block import kernels
from rpo.blocks.frames import dcm
from rpo.blocks.scene.rig import R_LOS_C

K = kernels()
L = np.asarray(R_LOS_C, dtype=float)


def _bits(a):
    return np.asarray(a, dtype=float).view(np.uint64)


def test_products_in_openblas_order():
    rng = np.random.default_rng(3)
    for _ in range(500):
        M, v, w = rng.normal(size=(3, 3)), rng.normal(size=3) * 10 ** rng.uniform(-6, 4), rng.normal(size=3)
        a, b = np.empty(3), np.empty(3)
        K.mv_rows(M.ravel(), v, a)
        K.mv_t(M, v, b)
        assert K.dot3(v, w) == v @ w
        np.testing.assert_array_equal(_bits(a), _bits(M @ v))
        np.testing.assert_array_equal(_bits(b), _bits(M.T @ v))


def _numpy_law(r, v, w, w_C, q, ref, gains, law, los_rate, f_T):
    """The law as ControllerBlock wrote it before the kernel (sliding_mode's functions)."""
    k_p, alpha_p, eps_p, m_C, k_a1, k_a2, alpha_a, eps_a, I_C = gains
    r_req, v_req, a_req = ref
    D_CT = dcm(q).T
    r_e, v_e = sm.position_errors(r, v, D_CT, w, r_req, None if law == 0 else v_req)
    S_p = v_e + k_p * r_e
    F = sm.reaching_law(S_p, alpha_p, m_C, eps_p)
    if law >= 2:
        F = F + m_C * sm.reference_acceleration(D_CT, w, r_req, v_req, a_req)
    r_aim = r + D_CT @ f_T
    v_aim = v - D_CT @ sm.cross(w, f_T)
    theta, q_e = sm.los_error(r_aim, L)
    w_ref = sm.rate_reference(D_CT, w, r_aim, v_aim, L, los_rate)
    S_a = sm.attitude_surface(w_C - w_ref, q_e, q, k_a1, k_a2)
    return F, sm.reaching_law(S_a, alpha_a, I_C, eps_a), S_p, r_e, S_a, theta


@pytest.mark.parametrize("law, los_rate", [(0, False), (1, True), (2, True), (2, False)])
def test_control_law_same_bits_as_numpy(law, los_rate):
    rng = np.random.default_rng(law + 10 * los_rate)
    I_C = np.array([0.04, 0.035, 0.045])
    gains = (0.05, 0.012, 0.06, 3.59, 0.3, 0.3, 0.094, 0.1567, I_C)
    prm = np.zeros(K.N_PRM)
    prm[[K.K_P, K.ALPHA_P, K.EPS_P, K.M_C, K.K_A1, K.K_A2, K.ALPHA_A, K.EPS_A]] = gains[:8]
    prm[K.POS_LAW], prm[K.LOS_RATE] = law, float(los_rate)
    for _ in range(300):
        r = np.array([0.3, -18.0, 0.2]) + rng.normal(0, 2.0, 3)
        v, w, w_C = rng.normal(0, 0.02, 3), rng.normal(0, 0.01, 3), rng.normal(0, 0.01, 3)
        q = rng.normal(size=4)
        q /= np.sqrt(q @ q)
        ref = rng.normal(0, 5.0, (3, 3))
        f_T = rng.normal(0, 0.5, 3)
        y = np.empty(K.N_OUT)
        K.control_law(np.concatenate((r, v, w, w_C, q)), ref, prm, I_C, f_T, L, np.zeros(3), y)
        F, T, S_p, r_e, S_a, theta = _numpy_law(r, v, w, w_C, q, ref, gains, law, los_rate, f_T)
        for got, want in ((y[K.F:K.F + 3], F), (y[K.T:K.T + 3], T), (y[K.S_P:K.S_P + 3], S_p),
                          (y[K.R_E:K.R_E + 3], r_e), (y[K.S_A:K.S_A + 3], S_a), (y[K.THETA], theta)):
            np.testing.assert_array_equal(_bits(got), _bits(want))


def test_usable_rejects_what_the_block_coasts_on():
    q = np.empty(4)
    good = (np.array([0.0, -18.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 0.0, 2.0]), np.zeros(3))
    assert K.usable(True, *good, q)
    np.testing.assert_array_equal(q, [0.0, 0.0, 0.0, 1.0])
    assert not K.usable(False, *good, q)
    assert not K.usable(True, good[0], good[1], np.zeros(4), good[3], q)  # |q| ~ 0
    assert not K.usable(True, np.array([0.0, 1e-4, 0.0]), *good[1:], q)  # |r| < 1 mm
    assert not K.usable(True, good[0], np.array([0.0, np.nan, 0.0]), good[2], good[3], q)


def test_fma_refuses_anything_but_three_doubles():
    """A 3x3 matrix where the flat inertia goes is a typing error, not garbage (it read NaN/inf once)."""
    from numba.core.errors import TypingError

    with pytest.raises(TypingError):
        K.mv_rows(np.eye(3), np.ones(3), np.empty(3))
    with pytest.raises(TypingError):
        K.dot3(np.eye(3), np.eye(3))
