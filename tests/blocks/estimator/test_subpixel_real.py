"""Sub-pixel refinement on a real textured stereo pair with ground truth.

Reference: the Middlebury 2014 *motorcycle* pair shipped with scikit-image
(``skimage.data.stereo_motorcycle``: left, right, ground-truth disparity of
the left view, ``inf`` where unknown). The refinement must be no worse than
StereoBM's own 1/16 px parabola on the same pixels (median |error| and the
share of pixels off by more than 1 px), for the estimator's window and a small one.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from rpo.blocks.estimator.stereo import StereoConfig, disparity_map
from rpo.blocks.estimator.subpixel import locked_share, refine_disparity


@pytest.fixture(scope="module")
def motorcycle():
    data = pytest.importorskip("skimage.data", reason="scikit-image (the [dev] extra) ships the Middlebury pair")
    try:
        left, right, truth = data.stereo_motorcycle()
    except Exception as exc:  # pooch or file missing: the data is optional
        pytest.skip(f"skimage.data.stereo_motorcycle unavailable: {exc}")
    grey = [cv2.cvtColor(x, cv2.COLOR_RGB2GRAY) for x in (left, right)]
    return grey[0], grey[1], truth


def _errors(disp, truth, k):
    e = np.abs(disp[k] - truth[k])
    return float(np.median(e)), float(np.mean(e > 1.0))


@pytest.mark.parametrize("window", [9, 17])
def test_no_worse_than_stereobm_on_middlebury(motorcycle, window):
    left, right, truth = motorcycle
    cfg = StereoConfig(window=window, num_disparities=64, dark_threshold=0)  # truth spans 7-60 px
    bm = disparity_map(left, right, cfg, refine=False)
    k = (bm > 0) & np.isfinite(truth)
    assert k.sum() > 200_000  # ~250 000 of 370 000 pixels matched
    med_bm, bad_bm = _errors(bm, truth, k)
    med, bad = _errors(refine_disparity(left, right, bm, window, cfg.subpixel_sigma), truth, k)
    # measured (window 9 / 17): BM 0.132 / 0.164 px, 5.43 / 8.40 % bad; refined 0.132 / 0.164 px,
    # 5.43 / 8.40 % (ungated: 0.193 / 0.282 px, 8.59 / 13.59 %). Tolerance: 0.005 px, 0.1 point.
    assert med <= med_bm + 0.005 and bad <= bad_bm + 0.001, (med_bm, med, bad_bm, bad)
    # the ungated minimiser is the one that fails here, so the gate is what the test checks
    med_all, bad_all = _errors(refine_disparity(left, right, bm, window, cfg.subpixel_sigma, gate=None), truth, k)
    assert med_all > med_bm + 0.03 and bad_all > bad_bm + 0.01, (med_all, bad_all)


def test_locked_share_is_chance_on_uniform_fractions_and_one_on_whole_pixels():
    rng = np.random.default_rng(5)
    uniform = (rng.integers(16 * 10, 16 * 30, (200, 200)) / 16.0).astype(np.float32)
    share = locked_share(uniform)[50:150, 50:150]
    # values k - 1/16, k, k + 1/16 of 16 equally likely fractions: 3/16
    np.testing.assert_allclose(share.mean(), 3.0 / 16.0, atol=0.01)
    whole = np.round(uniform)
    np.testing.assert_allclose(locked_share(whole)[50:150, 50:150], 1.0)
    assert np.all(locked_share(np.zeros((40, 40), np.float32)) == 0.0)
