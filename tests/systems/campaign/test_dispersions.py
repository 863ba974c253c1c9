"""Each distribution against its analytic moments and support; the design's reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from rpo.systems.campaign import dispersions as D
from rpo.systems.campaign.spec import Dispersion, parse_campaign

N = 8000
# a sample mean of N draws of a unit-variance quantity is within 5/sqrt(N) ~ 0.056 with p > 1 - 6e-7
TOL = 5 / math.sqrt(N)


def draws(fn, *args, seed=1):
    rng = np.random.default_rng(seed)
    return np.array([fn(rng, *args) for _ in range(N)])


def test_uniform_moments_and_support():
    x = draws(D.uniform, 2.0, 5.0)
    assert x.min() >= 2.0 and x.max() < 5.0
    assert abs(x.mean() - 3.5) < TOL * 3 / math.sqrt(12)
    assert abs(x.var() - 9 / 12) < 0.02


def test_truncated_normal_matches_scipy_and_stays_in_bounds():
    x = draws(D.normal, 1.0, 2.0, 0.0, 6.0)
    assert x.min() >= 0.0 and x.max() <= 6.0
    ref = stats.truncnorm((0 - 1) / 2, (6 - 1) / 2, loc=1.0, scale=2.0)
    assert abs(x.mean() - ref.mean()) < TOL * ref.std()
    assert stats.kstest(x, ref.cdf).pvalue > 1e-3


def test_untruncated_normal_moments():
    x = draws(D.normal, -3.0, 0.5)
    assert abs(x.mean() + 3.0) < TOL * 0.5
    assert abs(x.std() - 0.5) < 0.01


def test_so3_uniform_mean_rotation_matrix_is_zero():
    q = draws(D.attitude)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    # Haar measure: E[R] = 0 (each element has variance 1/3)
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix().mean(axis=0), 0.0, atol=TOL / math.sqrt(3))


def test_cone_stays_within_half_angle_with_haar_angle_law():
    nominal, alpha = [0.2, -0.1, 0.5, 0.8], 0.3
    q = draws(D.attitude_in_cone, nominal, alpha)
    angle = (Rotation.from_quat(nominal).inv() * Rotation.from_quat(q)).magnitude()
    assert angle.max() <= alpha + 1e-12
    # restricted Haar law of the angle: CDF (t - sin t) / (alpha - sin alpha)
    assert stats.kstest(angle, lambda t: (t - np.sin(t)) / (alpha - math.sin(alpha))).pvalue > 1e-3


def test_sphere_directions_are_isotropic():
    v = draws(D.direction)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(v.mean(axis=0), 0.0, atol=TOL / math.sqrt(3))
    # var(x^2) = E[x^4] - 1/9 = 1/5 - 1/9 on the unit sphere: 5 sigma of the sample second moment
    np.testing.assert_allclose(np.cov(v.T), np.eye(3) / 3, atol=5 * math.sqrt(4 / 45 / N))


def test_cap_directions_uniform_in_cos_about_the_axis():
    axis, alpha = np.array([1.0, -2.0, 0.5]), 0.4
    v = draws(D.direction, axis, alpha)
    cos_t = v @ (axis / np.linalg.norm(axis))
    assert np.arccos(np.clip(cos_t, -1, 1)).max() <= alpha + 1e-9
    # uniform on the cap: cos(angle) uniform in [cos alpha, 1]
    assert stats.kstest(cos_t, stats.uniform(math.cos(alpha), 1 - math.cos(alpha)).cdf).pvalue > 1e-3


@pytest.mark.parametrize("dim", [1, 3, 6])
def test_ball_is_uniform_in_volume(dim):
    center, radius = np.arange(dim, dtype=float), 2.5
    x = draws(D.in_ball, center, radius)
    r = np.linalg.norm(x - center, axis=1)
    assert r.max() <= radius
    # uniform in volume: P(|x - c| <= r) = (r/R)^d
    assert stats.kstest(r, lambda s: (np.clip(s, 0, radius) / radius) ** dim).pvalue > 1e-3
    np.testing.assert_allclose(x.mean(axis=0), center, atol=TOL * radius)


def test_noise_seeds_are_fmi_integers():
    s = draws(D.noise_seed)
    assert s.min() >= 0 and s.max() < 2**31 - 1 and len(set(s.tolist())) > N - 5


def _campaign(dispersions: str, runs: int = 16, sampling: str = "random"):
    text = f'[campaign]\nsystem = "free_drift"\nruns = {runs}\nseed = 7\nsampling = "{sampling}"\n' + dispersions
    c = parse_campaign(text)
    # columns as resolve() would fill them (scalars here)
    return c.__class__(**{**c.__dict__, "dispersions": tuple(
        Dispersion(d.target, d.kind, d.args, (d.target,), "Integer" if d.kind == "seed" else "Real")
        for d in c.dispersions)})


UNI = '[dispersions."a.x"]\nkind = "uniform"\nlow = 0.0\nhigh = 1.0\n'
NORM = '[dispersions."a.y"]\nkind = "normal"\nmean = 0.0\nstd = 1.0\n'


def test_design_is_a_function_of_file_and_seed_only():
    assert D.design(_campaign(UNI + NORM)) == D.design(_campaign(UNI + NORM))
    # a dispersion added leaves the others' values unchanged (own stream per name)
    with_seed = D.design(_campaign(UNI + NORM + '[dispersions."a.s"]\nkind = "seed"\n'))
    assert [r["a.x"] for r in with_seed] == [r["a.x"] for r in D.design(_campaign(UNI + NORM))]
    # run i's values do not depend on how many runs there are
    assert D.design(_campaign(UNI, runs=4)) == D.design(_campaign(UNI, runs=16))[:4]


def test_lists_cycle_and_grids_are_full_factorial():
    rows = D.design(_campaign('[dispersions."a.l"]\nkind = "list"\nvalues = [1.0, 2.0, 3.0]\n'
                              '[dispersions."a.g"]\nkind = "grid"\nvalues = [10.0, 20.0]\n'
                              '[dispersions."a.h"]\nkind = "grid"\nvalues = [0.5, 0.25]\n', runs=5))
    assert [r["a.l"] for r in rows] == [1.0, 2.0, 3.0, 1.0, 2.0]
    assert [(r["a.g"], r["a.h"]) for r in rows] == [(10, 0.5), (10, 0.25), (20, 0.5), (20, 0.25), (10, 0.5)]


def test_latin_hypercube_hits_every_stratum_once():
    n = 50
    rows = D.design(_campaign(UNI + NORM, runs=n, sampling="lhs"))
    x = np.array([r["a.x"] for r in rows])
    y = stats.norm.cdf([r["a.y"] for r in rows])  # back to [0, 1): a normal goes through its quantile
    for u in (x, y):
        assert sorted(np.floor(u * n).astype(int).tolist()) == list(range(n))
