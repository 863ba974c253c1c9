"""The solar-cell grid is area-integrated over the pixel (no point-sampling aliasing)."""

import numpy as np
import pytest

from rpo.renderer._jit import kernels


def _supersampled(g, a, b, w, n=400):
    # independent reference: the gap indicator averaged over n x n sub-pixel samples
    s = (np.arange(n) + 0.5) / n - 0.5
    gg = g + a * s[None, :] + b * s[:, None]
    return float(np.mean(gg - np.floor(gg) < w))


@pytest.mark.parametrize("scale", [1e-5, 0.01, 0.1, 1.0, 5.0])
def test_gap_coverage_matches_supersampling(scale):
    k = kernels()
    rng = np.random.default_rng(3)
    for _ in range(60):
        g = rng.uniform(-30.0, 30.0)
        a, b = rng.normal(0.0, scale, 2)
        if rng.random() < 0.2:
            b = 0.0  # footprint along one pixel axis only (1-D box)
        ref = _supersampled(g, a, b, 0.08)
        assert abs(k.gap_coverage(g, a, b, 0.08) - ref) < 0.01, (g, a, b)


def test_gap_coverage_limits():
    k = kernels()
    # a point footprint is the indicator itself; a footprint of many periods is the duty cycle
    assert k.gap_coverage(3.05, 0.0, 0.0, 0.08) == 1.0
    assert k.gap_coverage(3.50, 0.0, 0.0, 0.08) == 0.0
    assert k.gap_coverage(0.3, 40.0, 0.0, 0.08) == pytest.approx(0.08, abs=1e-9)
    assert k.gap_coverage(0.3, 7.0, 3.0, 0.08) == pytest.approx(0.08, abs=1e-6)
