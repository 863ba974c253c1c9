"""Translational motion against independent references: potential gradient,
extended precision, Kepler's equation, Clohessy-Wiltshire, J2 nodal drift."""

import math
from decimal import Decimal, getcontext

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.constants import J2, MU, R_E
from rpo.blocks.dynamics.orbit import (differential_gravity, elements_to_inertial, gravity, gravity_pair, hill_frame,
                                       j2_acceleration)


def _potential(r):
    """Two-body + J2 gravitational potential [m^2/s^2] (P2 Legendre term)."""
    rn = np.linalg.norm(r)
    s = r[2] / rn
    return MU / rn * (1.0 - J2 * (R_E / rn) ** 2 * 0.5 * (3.0 * s * s - 1.0))


def test_gravity_is_the_gradient_of_the_potential():
    r = np.array([4.1e6, -3.3e6, 4.4e6])
    h = 1.0  # central differences: truncation ~h^2 U''' ~ 1e-13, rounding eps*U/h ~ 1e-8 m/s^2
    grad = np.array([(_potential(r + h * e) - _potential(r - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(gravity(*r, True), grad, atol=3e-8)
    np.testing.assert_allclose(np.subtract(gravity(*r, True), gravity(*r, False)), j2_acceleration(*r), atol=1e-15)
    for j2 in (False, True):
        np.testing.assert_allclose(gravity_pair(*r, 1.0, 2.0, 3.0, j2)[:3], gravity(*r, j2), rtol=1e-15)


@pytest.mark.parametrize("dr", [(0.0, 18.0, 0.0), (3e-3, -1e-3, 2e-3), (250.0, -1200.0, 40.0)])
def test_differential_gravity_matches_exact_arithmetic(dr):
    rT = (-2.1e6, 5.9e6, 2.7e6)
    # reference: the naive difference in 40-digit decimal arithmetic (inputs are exact binary floats)
    getcontext().prec = 40
    rt = [Decimal(c) for c in rT]
    rc = [a + Decimal(b) for a, b in zip(rt, dr)]
    g = lambda r: [-Decimal(MU) * c / sum(x * x for x in r).sqrt() ** 3 for c in r]  # noqa: E731
    ref = np.array([float(a - b) for a, b in zip(g(rc), g(rt))])
    got = np.array(differential_gravity(rT, dr, False))
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=0.0)
    got_j2 = np.array(differential_gravity(rT, dr, True)) - got
    np.testing.assert_allclose(got_j2, np.subtract(j2_acceleration(*np.add(rT, dr)), j2_acceleration(*rT)), atol=1e-18)


def test_elements_to_inertial_has_the_right_invariants():
    a, e, i, raan, argp, u = 7.2e6, 0.12, 1.1, 0.7, 0.4, 2.0
    r, v = elements_to_inertial(a, e, i, raan, argp, u)
    h = np.cross(r, v)
    np.testing.assert_allclose(0.5 * v @ v - MU / np.linalg.norm(r), -MU / (2 * a), rtol=1e-13)  # vis-viva
    np.testing.assert_allclose(np.linalg.norm(h), math.sqrt(MU * a * (1 - e * e)), rtol=1e-13)
    np.testing.assert_allclose(math.acos(h[2] / np.linalg.norm(h)), i, atol=1e-13)
    node = np.cross([0, 0, 1], h)
    np.testing.assert_allclose(math.atan2(node[1], node[0]), raan, atol=1e-13)
    np.testing.assert_allclose(math.acos(node @ r / np.linalg.norm(node) / np.linalg.norm(r)), u, atol=1e-12)
    ecc_vec = np.cross(v, h) / MU - r / np.linalg.norm(r)
    np.testing.assert_allclose(np.linalg.norm(ecc_vec), e, atol=1e-13)


def test_hill_frame_rate_matches_finite_differences_with_j2():
    y0 = np.concatenate(elements_to_inertial(6.9e6, 0.01, 0.9, 0.3, 0.0, 0.5))
    f = lambda t, y: np.concatenate([y[3:], gravity(*y[:3], True)])  # noqa: E731
    D = lambda y: np.reshape(hill_frame(y[:3], y[3:], j2_acceleration(*y[:3]))[0], (3, 3))  # noqa: E731
    h = 0.01  # central difference: truncation ~ w^3 h^2 / 6 ~ 1e-14, rounding ~ eps / h ~ 1e-14
    ends = [solve_ivp(f, (0.0, s), y0, method="DOP853", rtol=1e-13, atol=1e-9).y[:, -1] for s in (-h, h)]
    W = -(D(ends[1]) - D(ends[0])) / (2 * h) @ D(y0).T  # dD_HI/dt = -[w x] D_HI
    w_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
    _, w = hill_frame(y0[:3], y0[3:], j2_acceleration(*y0[:3]))
    assert abs(w[0]) > 1e-7  # J2 does tilt the plane here: the test is not trivial
    np.testing.assert_allclose(w_fd, w, atol=3e-12)


# --- Kepler's equation (independent two-body reference) ----------------------------
def kepler(r0, v0, t):
    """Two-body state after t by the f and g functions and Kepler's equation in dE."""
    r0n = np.linalg.norm(r0)
    a = 1.0 / (2.0 / r0n - v0 @ v0 / MU)
    n = math.sqrt(MU / a**3)
    sig = r0 @ v0 / math.sqrt(MU)
    M = n * t
    E = M
    for _ in range(50):  # Newton on M = dE - (1 - r0/a) sin dE + sig/sqrt(a) (1 - cos dE)
        F = E - (1 - r0n / a) * math.sin(E) + sig / math.sqrt(a) * (1 - math.cos(E)) - M
        dF = 1 - (1 - r0n / a) * math.cos(E) + sig / math.sqrt(a) * math.sin(E)
        E -= F / dF
    r = a + (r0n - a) * math.cos(E) + sig * math.sqrt(a) * math.sin(E)
    f = 1 - a / r0n * (1 - math.cos(E))
    g = t - (E - math.sin(E)) / n
    fd = -math.sqrt(MU * a) / (r * r0n) * math.sin(E)
    gd = 1 - a / r * (1 - math.cos(E))
    return f * r0 + g * v0, fd * r0 + gd * v0


def _run(params, t_end, dt=10.0):
    """Block stepped at dt with RK4 sub-steps of max_step_s (0.1 s unless set)."""
    b = DynamicsBlock(params)
    outs = [b.initialize(0.0, {})]
    for k in range(int(round(t_end / dt))):
        outs.append(b.step(k * dt, dt, {}))
    return b, outs


def _state0(params):
    b = DynamicsBlock(params)
    b.initialize(0.0, {})
    return b.r_T_I, b.v_T_I, b.r_C_I, b.v_C_I


@pytest.mark.parametrize("ecc", [0.0, 0.1])
def test_target_and_chaser_follow_keplers_equation(ecc):
    params = {"ecc": ecc, "altitude_m": 1500e3, "argp_rad": 0.8, "arg_lat_rad": 1.9, "raan_rad": 0.4,
              "r_TC_H0": [300.0, -1500.0, 200.0], "v_TC_H0": [0.3, 0.5, -0.2]}
    rT0, vT0, rC0, vC0 = _state0(params)
    t_end = 8000.0  # > one orbit (6960 s for a = R_E + 1500 km)
    b, _ = _run(params, t_end)
    rT_ref, vT_ref = kepler(rT0, vT0, t_end)
    rC_ref, _ = kepler(rC0, vC0, t_end)
    # RK4 at 0.1 s: truncation ~(n h)^4 per radian ~1e-16 -> ~1e-8 m; the bound leaves a factor ~100
    np.testing.assert_allclose(b.r_T_I, rT_ref, atol=1e-6)
    np.testing.assert_allclose(b.v_T_I, vT_ref, atol=1e-9)
    np.testing.assert_allclose(b.r_C_I, rC_ref, atol=1e-6)
    # the relative position, carried separately, against the difference of the two Kepler solutions
    # (the reference itself is only good to ~eps * 7e6 m = 1.5e-9 m per body)
    np.testing.assert_allclose(np.array(b.x[6:9]), rC_ref - rT_ref, atol=1e-6)


def test_relative_position_at_18m_is_precise():
    """18 m, one orbit: the block against the difference of two Kepler solutions (< 1e-6 m)."""
    params = {"r_TC_H0": [0.5, 18.0, -0.3], "v_TC_H0": [1e-3, -2e-3, 5e-4]}
    rT0, vT0, rC0, vC0 = _state0(params)
    t_end = 5677.0
    b, _ = _run(params, t_end, dt=t_end / 500)
    rT, _ = kepler(rT0, vT0, t_end)
    rC, _ = kepler(rC0, vC0, t_end)
    np.testing.assert_allclose(np.array(b.x[6:9]), rC - rT, atol=1e-6)


# --- Clohessy-Wiltshire (linear relative motion about a circular orbit) ----------------
def cw(r0, v0, n, t):
    """CW closed form: X radial, Y along-track, Z normal; v = Hill-frame derivative."""
    x0, y0, z0 = r0
    u0, w0, s0 = v0
    s, c = math.sin(n * t), math.cos(n * t)
    r = np.array([(4 - 3 * c) * x0 + s / n * u0 + 2 * (1 - c) / n * w0,
                  6 * (s - n * t) * x0 + y0 - 2 * (1 - c) / n * u0 + (4 * s - 3 * n * t) / n * w0,
                  c * z0 + s / n * s0])
    v = np.array([3 * n * s * x0 + c * u0 + 2 * s * w0,
                  -6 * n * (1 - c) * x0 - 2 * s * u0 + (4 * c - 3) * w0,
                  -n * s * z0 + c * s0])
    return r, v


@pytest.mark.parametrize("t_end", [1000.0, 5677.0])
def test_relative_motion_matches_clohessy_wiltshire(t_end):
    r0, v0 = np.array([0.0, 18.0, 0.0]), np.array([2e-3, -1e-3, 3e-3])
    params = {"r_TC_H0": r0, "v_TC_H0": v0, "j2_on": False, "ecc": 0.0}
    _, outs = _run(params, t_end, dt=t_end / 200)
    a = R_E + 500e3
    n = math.sqrt(MU / a**3)
    ts = np.linspace(0.0, t_end, 201)
    ref = np.array([cw(r0, v0, n, t)[0] for t in ts])
    got = np.array([o["r_TC_H"] for o in outs])
    r_max = np.linalg.norm(ref, axis=1).max()
    # CW drops the second-order differential gravity, |f| <= (3/2) n^2 r^2 / a. The linear response
    # to a forcing f held for t is bounded by (3/2 t^2 + 4 (1 - cos n t)/n^2 + ...) f <= 4 f t^2 for
    # n t <= 2 pi (the along-track secular term dominates). Eccentricity 0, J2 off: nothing else.
    bound = 4.0 * 1.5 * n**2 * r_max**2 / a * t_end**2
    err = np.abs(got - ref).max()
    assert err < bound, (err, bound)
    assert bound < (5e-4 if t_end == 1000.0 else 5e-2)  # the bound itself is small enough to mean something
    v_ref = np.array(cw(r0, v0, n, t_end)[1])
    np.testing.assert_allclose(outs[-1]["v_TC_H"], v_ref, atol=bound / t_end * 4)


def test_clohessy_wiltshire_residual_is_quadratic_in_the_separation():
    """Halving the initial state divides the CW residual by 4: it is the neglected
    second-order gravity, not integration or rounding error."""
    a = R_E + 500e3
    n = math.sqrt(MU / a**3)
    t_end = 5677.0
    errs = []
    for k in (1.0, 0.5):
        r0, v0 = k * np.array([0.0, 18.0, 0.0]), k * np.array([2e-3, -1e-3, 3e-3])
        b, _ = _run({"r_TC_H0": r0, "v_TC_H0": v0}, t_end, dt=t_end / 50)
        errs.append(np.abs(b.step(t_end, 0.0, {})["r_TC_H"] - cw(r0, v0, n, t_end)[0]).max())
    np.testing.assert_allclose(errs[0] / errs[1], 4.0, rtol=0.02)


def test_j2_regresses_the_node_at_the_secular_rate():
    a, inc = R_E + 500e3, 0.9005898940290741
    n = math.sqrt(MU / a**3)
    period = 2 * math.pi / n
    b, _ = _run({"j2_on": True, "max_step_s": 10.0}, 10 * period, dt=period / 100)
    h = np.cross(b.r_T_I, b.v_T_I)
    raan = math.atan2(h[0], -h[1])
    expected = -1.5 * n * J2 * (R_E / a) ** 2 * math.cos(inc) * 10 * period
    # short-period oscillation of the osculating node ~J2 (R/a)^2 ~ 1e-3 rad against 0.054 rad
    np.testing.assert_allclose(raan, expected, rtol=0.03)
