"""Issue 11's envelope metrics on synthetic runs with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.systems.reports.envelope import EnvelopeTargets, conditions, estimator_instants, outcome, release_indices

DT, T_END, PERIOD = 0.5, 100.0, 5.0  # control step, run length, image period [s]


def _run(points=500, reliable=True, valid=True):
    """A 100 s run with an image every 5 s: ``points`` and ``reliable`` per image (scalars or lists)."""
    t = np.arange(0.0, T_END + DT / 2, DT)
    names = ("time", "estimator.images_processed", "estimator.n_points", "estimator.meas_reliable",
             "estimator.est_valid")
    s = np.zeros(t.size, dtype=[(n, float) for n in names])
    s["time"] = t
    k = np.floor(t / PERIOD + 1e-9).astype(int)  # image k released at k * 5 s, held until the next
    n_img = k.max() + 1
    s["estimator.images_processed"] = k + 1
    s["estimator.n_points"] = np.broadcast_to(points, n_img)[k]
    s["estimator.meas_reliable"] = np.broadcast_to(reliable, n_img)[k]
    s["estimator.est_valid"] = valid
    return s


def _errors(t, t_in, t_out=math.inf, small=(0.5, 0.05), big=(40.0, 2.0)):
    """Attitude [deg] and position [m] errors: small on [t_in, t_out), big elsewhere."""
    inside = (t >= t_in) & (t < t_out)
    return np.where(inside, small[0], big[0]), np.where(inside, small[1], big[1])


def test_release_indices_include_the_first_image():
    s = _run()
    np.testing.assert_array_equal(s["time"][release_indices(s)], np.arange(0.0, 100.1, 5.0))


def test_converged_when_inside_the_bounds_within_60_s_of_the_first_usable_image():
    s = _run(points=[50, 80] + [500] * 19)  # images at 0 and 5 s below min_points: first usable at 10 s
    att, pos = _errors(s["time"], 35.0)
    out = outcome(s, att, pos, min_points=100)
    assert out["first_usable_time"] == 10.0 and out["usable_images"] == 19
    assert out["converged"] == 1.0 and out["convergence_time"] == pytest.approx(25.0)
    # exactly 60 s after counts (inclusive); one sample later does not
    assert outcome(s, *_errors(s["time"], 70.0), min_points=100)["converged"] == 1.0
    late = outcome(s, *_errors(s["time"], 70.5), min_points=100)
    assert late["converged"] == 0.0 and math.isnan(late["convergence_time"])


def test_not_converged_when_leaving_the_bounds_or_invalid_or_one_bound_missed():
    s = _run()
    assert outcome(s, *_errors(s["time"], 10.0, t_out=80.0), min_points=100)["converged"] == 0.0
    # attitude inside, position 0.25 m > 0.2 m: not converged
    att, _ = _errors(s["time"], 10.0)
    assert outcome(s, att, np.full(s.size, 0.25), min_points=100)["converged"] == 0.0
    # small errors but no valid estimate after 50 s: the controller would hold safe, not converged
    s_invalid = _run(valid=s["time"] < 50.0)
    assert outcome(s_invalid, *_errors(s["time"], 10.0), min_points=100)["converged"] == 0.0
    assert outcome(s, *_errors(s["time"], 10.0), min_points=100)["converged"] == 1.0


def test_no_usable_image_means_no_convergence():
    s = _run(points=99)
    out = outcome(s, *_errors(s["time"], 0.0), min_points=100)
    assert out["usable_images"] == 0 and out["converged"] == 0.0 and math.isnan(out["first_usable_time"])


def test_false_reliable_counts_reliable_images_with_a_large_attitude_error():
    reliable = [1.0] * 21
    reliable[4] = 0.0  # t = 20 s: unreliable, and its large error is not counted
    s = _run(reliable=reliable)
    att = np.full(s.size, 1.0)
    for t_img, err in ((10.0, 7.0), (20.0, 30.0), (30.0, 5.0), (40.0, 5.01)):
        att[np.isclose(s["time"], t_img)] = err  # the sample where that image's measurement appears
    out = outcome(s, att, np.zeros(s.size), min_points=100)
    assert out["false_reliable"] == 2  # 7 and 5.01 deg; 5.0 is not above the 5 deg threshold
    assert EnvelopeTargets.false_reliable_deg == 5.0


def test_conditions_against_known_geometry():
    s = np.zeros(3, dtype=[(f"dynamics.{v}[{i}]", float) for v, n in
                           (("r_CT_C", 3), ("q_TC", 4), ("sun_C", 3), ("omega_IT_T", 3)) for i in range(1, n + 1)])
    q_true = Rotation.from_euler("z", 20, degrees=True).as_quat()
    for i, x in enumerate((0.0, -30.0, 0.0)):
        s[f"dynamics.r_CT_C[{i + 1}]"] = x
    for i in range(4):
        s[f"dynamics.q_TC[{i + 1}]"] = q_true[i]
    for name, v in (("sun_C", (0.0, -2.0, 2.0)), ("omega_IT_T", np.radians((3.0, 0.0, 4.0)))):
        for i in range(3):
            s[f"dynamics.{name}[{i + 1}]"] = v[i]
    q_prior = (Rotation.from_euler("x", 90, degrees=True) * Rotation.from_quat(q_true)).as_quat()
    c = conditions(s, np.array([1.0, -28.0, 2.0]), q_prior)
    assert c["prior_attitude_error"] == pytest.approx(90.0)
    assert c["prior_position_error"] == pytest.approx(3.0)  # |(1, 2, 2)|
    assert c["sun_boresight_angle"] == pytest.approx(45.0)  # boresight -Y_C, Sun in the -Y/+Z plane
    assert c["initial_range"] == pytest.approx(30.0)
    assert c["tumble_rate"] == pytest.approx(5.0)  # |(3, 0, 4)| deg/s


def test_estimator_instants_are_the_multiples_of_its_step():
    t = np.round(np.arange(0.0, 2.05, 0.1), 10)
    np.testing.assert_array_equal(t[estimator_instants(t, 0.5)], [0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_array_equal(t[estimator_instants(t + 3.0, 0.5)] , [0.0, 0.5, 1.0, 1.5, 2.0])  # from t0


def _leading_estimate(t, step=0.5, rate_deg=10.0):
    """Attitude error of an exact estimator stepped every ``step``: it publishes x(t + h) from t on."""
    k = (t - t[0]) / step
    lead = (np.ceil(k - 1e-6) - k) * step  # 0 at its own instants, up to 0.4 s inside its step
    return rate_deg * lead


def test_a_step_ahead_estimate_is_judged_at_the_estimators_own_instants():
    t = np.round(np.arange(0.0, 100.05, 0.1), 10)
    s = np.zeros(t.size, dtype=[(n, float) for n in ("time", "estimator.images_processed", "estimator.n_points",
                                                     "estimator.meas_reliable", "estimator.est_valid")])
    s["time"], s["estimator.est_valid"], s["estimator.meas_reliable"] = t, 1.0, 1.0
    k = np.floor(t / PERIOD + 1e-9).astype(int)
    s["estimator.images_processed"] = np.where(t > 0, np.ceil(t / PERIOD - 1e-9), 0) + 1  # released a row late
    s["estimator.n_points"] = 500
    att = 0.5 + _leading_estimate(t)  # 0.5 deg at the instants, up to 4.5 deg in between (10 deg/s tumble)
    att[(k == 3) & (t > 15.0)] += 1.0  # image 3's measurement: 1.5 deg at its instant 15.5 s, 5.5 deg at 15.1 s
    pos = np.full(t.size, 0.05)
    every_row = outcome(s, att, pos, min_points=100)
    assert every_row["converged"] == 0.0  # the lead alone exceeds 2 deg at 0.1 s into each step
    judged = outcome(s, att, pos, min_points=100, instants=estimator_instants(t, 0.5))
    assert judged["converged"] == 1.0 and judged["convergence_time"] == 0.0
    assert judged["false_reliable"] == 0.0 and every_row["false_reliable"] > 0.0
    assert judged["attitude_error_final"] == pytest.approx(0.5)
