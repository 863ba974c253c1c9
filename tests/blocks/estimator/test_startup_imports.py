"""The estimator imports without scipy.stats and scipy.ndimage (start-up, issue 13), with the same numbers."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import chi2

from rpo.blocks.estimator.reliability import gate_threshold


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
                         capture_output=True, text=True, check=True, timeout=120)
    return set(out.stdout.split())


def test_estimator_block_imports_without_scipy_stats():
    mods = _modules_after("import rpo.blocks.estimator.block")
    assert "filterpy.kalman" in mods  # filterpy's filters are still the ones used
    assert "scipy.stats" not in mods
    assert "scipy.ndimage" not in mods


@pytest.mark.parametrize("code", [
    "import filterpy.stats\nassert filterpy.stats.multivariate_gaussian.__module__ == 'filterpy.stats.stats'",
    # as an attribute of the package
    "import filterpy\nassert filterpy.stats.norm_cdf.__module__ == 'filterpy.stats.stats'",
    "from filterpy.discrete_bayes import predict\n"
    "assert predict.__module__ == 'filterpy.discrete_bayes.discrete_bayes'",
])
def test_deferred_filterpy_modules_are_the_real_ones_afterwards(code):
    # the placeholders are gone: filterpy's own modules load on first use, with what they import
    mods = _modules_after("import rpo.blocks.estimator.ekf\n" + code)
    assert ("scipy.stats" if "stats" in code else "scipy.ndimage") in mods


def test_kalman_filter_log_likelihood_is_filterpys():
    # in a fresh interpreter, so that the deferred logpdf is the one KalmanFilter calls
    code = (
        "import sys, numpy as np\n"
        "from rpo.blocks.estimator._filterpy import KalmanFilter\n"
        "kf = KalmanFilter(dim_x=2, dim_z=1)\n"
        "kf.F, kf.H, kf.R = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[1.0, 0.0]]), np.array([[0.5]])\n"
        "kf.predict(); kf.update(np.array([0.3]))\n"
        "assert 'scipy.stats' not in sys.modules\n"
        "ll = kf.log_likelihood\n"
        "from filterpy.stats import logpdf\n"
        "print(repr(float(ll)), repr(float(logpdf(x=kf.y, cov=kf.S))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    ll, ref = (float(x) for x in out.stdout.split())
    assert ll == ref  # filterpy.stats' own logpdf
    # S = F P F' + Q + R = 3 + 0.5 (P = Q = I), y = 0.3
    assert ll == pytest.approx(-0.5 * (np.log(2 * np.pi * 3.5) + 0.09 / 3.5))


@pytest.mark.parametrize("dof", [1, 2, 3, 6])
def test_gate_threshold_is_chi2_ppf_bit_for_bit(dof):
    p = np.r_[0.5, 0.9, 0.95, 0.99, 0.999, 0.9999, np.random.default_rng(dof).uniform(1e-6, 1 - 1e-9, 500)]
    got = np.array([gate_threshold(float(x), dof) for x in p])
    np.testing.assert_array_equal(got, chi2.ppf(p, dof))
