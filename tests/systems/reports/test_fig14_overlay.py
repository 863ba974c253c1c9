"""Fig. 14 overlay: a pair the estimator refuses is drawn without points, not a crashed report."""

from __future__ import annotations

import numpy as np

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.imagecodec import encode_image
from rpo.systems.reports.fig14 import overlay_points


def test_a_saturated_pair_is_drawn_as_refused():
    block = VisionEstimatorBlock()
    img = np.zeros((480, 640), np.uint8)
    img[100:300, 200:500] = 255  # 20 % of the pixels saturated: the Sun or its glare in view
    text = encode_image(img)
    pts = overlay_points(block, text, text, np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, -18.0, 0.0]))
    assert not pts["ok"] and pts["why"].startswith("refused") and len(pts["measured_uv"]) == 0
    np.testing.assert_array_equal(pts["image"], img)
