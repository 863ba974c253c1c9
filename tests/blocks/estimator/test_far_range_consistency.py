"""Filter consistency at 35 m on a seeded rendered image sequence, against the renderer's truth.

Twenty pairs 5 s apart of the default target tumbling at 3 deg/s, 35 m away, seen
by the default rig; each pair measured from the filters' prediction and fused
(:class:`~rpo.blocks.estimator.fusion.Fusion`, the block's configuration). The
truth is the torque-free motion the estimator's own model integrates
(:func:`~rpo.blocks.estimator.models.propagate_attitude`): {C} = {H} = {I} held,
the target still in {C}.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.estimator.ekf import attitude_error
from rpo.blocks.estimator.fusion import Fusion
from rpo.blocks.estimator.models import propagate_attitude
from rpo.renderer.render import Renderer

RANGE, N_IMAGES, IMAGE_S = 35.0, 20, 5.0
Q_ID = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def sequence():
    rng = np.random.default_rng(0)
    r = np.array([0.0, -RANGE, 0.0])
    block = VisionEstimatorBlock({"r_CT_C0": list(r)})
    f = Fusion(block.fusion_config)
    f.start(0.0)
    f.set_inputs(Q_ID, Q_ID, np.zeros(3))
    q = np.array([0.2, -0.4, 0.3, 0.84])
    q /= np.linalg.norm(q)
    omega = np.radians(3.0) * rng.normal(size=3) / np.sqrt(3.0)  # the rate guess 0 is within sigma_omega0
    sun = np.array([0.3, 0.9, 0.3]) / np.linalg.norm([0.3, 0.9, 0.3])
    renderer, rows, t = Renderer(), [], 0.0
    for _ in range(N_IMAGES):
        frame = renderer.render(r, q, sun)
        r_pred, q_pred = f.predicted_pose(t, r, q)
        m = block.pipeline.measure(t, frame.left, frame.right, q_pred, r_pred)
        nis = f.att.innovation(m.q_TC, f.cfg.R_att_for(m)).nis if f.initialized and m.ok else np.nan
        v = f.fuse(m)
        e = attitude_error(q, f.att.q_TI)  # q_TC = q_TI with {C} = {I}
        rows.append((v.reliable, v.labelled, np.degrees(np.linalg.norm(e)),
                     float(e @ np.linalg.solve(f.att.P[:3, :3], e)), nis))
        for k in range(10):
            f.advance(t + 0.5 * k, 0.5)
        t += IMAGE_S
        q, omega = propagate_attitude(q, omega, block.fusion_config.I_T, IMAGE_S)
    return np.array(rows, float)


def test_every_fit_at_35_m_is_fused(sequence):
    assert np.all(sequence[:, 0] > 0)


def test_innovations_are_consistent(sequence):
    # mean NIS of 19 tracking images: chi2 with 57 dof / 19; its 99 % point is 4.2 (measured 0.74:
    # the fits of one sequence share the view's bias, so an innovation is smaller than its noise)
    nis = sequence[1:, 4]
    assert np.mean(nis) <= chi2.ppf(0.99, 3 * nis.size) / nis.size


def test_estimation_errors_are_consistent_within_the_correlation_factor(sequence):
    # mean NEES 3 for a consistent filter; measured 2.4 here and 3.2-5.6 on five other
    # seeded sequences: the fits' shared bias does not average out as independent noise would
    assert np.mean(sequence[:, 3]) <= 6.5


def test_labelled_estimates_are_within_5_deg_and_the_end_within_2_5(sequence):
    labelled = sequence[:, 1] > 0
    assert labelled[-5:].all()  # trusted once enough fits are averaged
    assert not labelled[0]  # the first fix alone (3.5 deg per axis at 35 m) is not
    assert np.all(sequence[labelled, 2] <= 5.0)
    assert np.all(sequence[-5:, 2] <= 2.5), sequence[-5:, 2]  # measured 1.7-2.1 deg
