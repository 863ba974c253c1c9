"""Synchronised guidance and its feasibility, against numerical differentiation and limits."""

import math

import numpy as np
import pytest

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.controller.feasibility import design_check, hold_acceleration, omega_dot
from rpo.blocks.controller.guidance import WaypointTable
from rpo.blocks.controller.synchronise import SyncSchedule, blended_reference, inertial_acceleration, rotate_frozen
from rpo.blocks.dynamics.target_motion import Nutation
from rpo.blocks.errors import ParameterError

DEG = math.pi / 180.0
# a fast, strongly nutating body, so every term of the reference is large
NUT = Nutation(spin_rate=5.0 * DEG, nutation_angle=20.0 * DEG, I_t=1000.0, inertia_ratio=1.5, axis=1)
I_T = np.array(NUT.inertia()).reshape(3, 3)
TABLE = WaypointTable(t=np.array([0.0, 40.0]), r_T=np.array([[1.0, 18.0, -2.0], [0.0, 8.0, 3.0]]))
SCHED = SyncSchedule.from_params([5.0, 30.0, 31.0, 60.0])


def _inertial_path(t_end=60.0, h=0.005):
    """Reference point in {I} along the nutation, D_TI integrated with rotate_frozen at midpoint rates."""
    D_TI, out = np.eye(3), []
    for k in range(int(round(t_end / h)) + 1):
        t = k * h
        w, wd = NUT.omega_T(t), omega_dot(NUT.omega_T(t), I_T, np.linalg.inv(I_T))
        # {R} = {T} at t = 0 and {I} = {R}: D_TR = D_TI
        r, v, a = blended_reference(TABLE.reference(t), SCHED.fraction(t), D_TI, w, wd)
        out.append((t, D_TI.T @ r, D_TI.T @ inertial_acceleration(w, wd, r, v, a)))
        D_TI = rotate_frozen(D_TI, NUT.omega_T(t + 0.5 * h), h)
    return out


def test_blended_reference_acceleration_matches_the_inertial_path():
    path = _inertial_path()
    t = np.array([p[0] for p in path])
    x = np.array([p[1] for p in path])
    a = np.array([p[2] for p in path])
    k = 20  # central second difference over +-0.1 s
    a_fd = (x[2 * k:] - 2 * x[k:-k] + x[:-2 * k]) / (k * 0.005) ** 2
    tc = t[k:-k]
    # away from the jerk steps where a quintic starts or ends (the difference is O(h) there)
    smooth = np.all(np.abs(tc[:, None] - np.array([0.0, 5.0, 30.0, 31.0, 40.0, 60.0])) > 0.15, axis=1)
    assert np.abs(a[k:-k]).max() > 1e-2  # the reference does accelerate (5 deg/s at 18 m)
    # measured 1.3e-5 m/s^2 (h^2 x''''/12 and the midpoint integration of D_TI); dropping the
    # Coriolis or the Euler term moves it by > 1e-2
    np.testing.assert_allclose(a_fd[smooth], a[k:-k][smooth], rtol=0, atol=3e-5)


def test_unsynchronised_point_at_rest_needs_no_acceleration():
    rng = np.random.default_rng(3)
    w, wd = rng.normal(size=3) * 0.05, rng.normal(size=3) * 1e-3
    D = rotate_frozen(np.eye(3), rng.normal(size=3), 1.0)
    still = (np.array([2.0, 18.0, 1.0]), np.zeros(3), np.zeros(3))
    r, v, a = blended_reference(still, (0.0, 0.0, 0.0), D, w, wd)
    np.testing.assert_allclose(inertial_acceleration(w, wd, r, v, a), 0.0, atol=1e-15)
    r, v, a = blended_reference(still, (1.0, 0.0, 0.0), D, w, wd)  # synchronised: the full terms
    np.testing.assert_allclose(inertial_acceleration(w, wd, r, v, a),
                               np.cross(w, np.cross(w, still[0])) + np.cross(wd, still[0]), atol=1e-15)


def test_schedule_is_smooth_and_respects_the_plateau():
    s = SyncSchedule.from_params([10.0, 20.0, 30.0, 40.0], s_max=0.4)
    assert s.fraction(0.0) == (0.0, 0.0, 0.0)
    assert s.fraction(25.0)[0] == pytest.approx(0.4)
    assert s.fraction(45.0)[0] == pytest.approx(0.0)
    assert s.fraction(15.0)[1] > 0 > s.fraction(35.0)[1]
    with pytest.raises(ParameterError, match="sync_t"):
        SyncSchedule.from_params([10.0, 5.0, 30.0, 40.0])


def test_feasibility_finds_the_centripetal_demand():
    w = np.array([0.0, 0.0, 0.02])  # a flat spinner about Z: no Euler term
    f = design_check(np.array([[18.0, 0.0, 0.0]]), w, np.diag([1.0, 2.0, 3.0]), 100.0, (1e-3, 1e-3),
                     np.array([0.04, 0.035, 0.045]))
    assert f.a_required == pytest.approx(18.0 * 0.02**2)  # w^2 r
    assert not f.ok and f.s_max == pytest.approx(1e-3 / (18.0 * 0.02**2))
    assert "needs 7.2 mm/s2 (available 1 mm/s2)" in f.message()
    assert hold_acceleration(np.array([0.0, 0.0, 18.0]), w, np.zeros(3)) == 0.0  # on the spin axis


def _ctl(**params):
    base = {"I_T": NUT.inertia(), "pos_law": 3, "wp_n": 2, "wp_t": [0.0, 100.0] + [101.0 + i for i in range(6)],
            "wp_r_T": [0.0, 18.0, 0.0] * 8}
    return ControllerBlock({**base, **params})


def test_infeasible_hold_is_refused_in_one_line_or_flown_partially():
    fast = [0.0, 0.0, 10.0 * DEG]  # 10 deg/s about Z with the point 18 m off the axis: 0.55 m/s2
    with pytest.raises(ParameterError, match=r"needs 548 mm/s2 \(available 6.96 mm/s2\)") as e:
        _ctl(omega_IT_T_design=fast)
    assert "\n" not in str(e.value)
    c = _ctl(omega_IT_T_design=fast, sync_limit=1)
    assert c.sync is not None and c.sync.s_max == pytest.approx(6.96e-3 / 0.548, rel=2e-3)
    u = {"r_CT_C": np.array([0.0, -18.0, 0.0]), "v_TC_C": np.zeros(3), "q_TC": np.array([0, 0, 0, 1.0]),
         "omega_IT_T": np.array(fast), "omega_IC_C": np.zeros(3)}
    y = c.initialize(0.0, u)
    assert y["sync_fraction"] == pytest.approx(c.sync.s_max)
    assert not y["sync_feasible"] and y["a_sync_req"] == pytest.approx(18.0 * (10 * DEG) ** 2)


def test_feasible_nutation_passes_and_sets_no_plateau():
    c = _ctl(omega_IT_T_design=NUT.omega_T(0.0) / 5.0)  # 1 deg/s spin at 18 m
    assert c.feasibility.ok and c.sync is None
    assert 1e-4 < c.feasibility.a_required < c.feasibility.a_available
