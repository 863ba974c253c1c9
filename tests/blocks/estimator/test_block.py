"""VisionEstimatorBlock on rendered pairs: accuracy at the true pose, bad
input flagged and coasted, validity, latency, parameters, docs table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import ParameterError
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.estimator.spec import SPEC
from rpo.blocks.frames import angle_between
from rpo.blocks.imagecodec import encode_image
from rpo.renderer.block import CameraBlock

REPO = Path(__file__).resolve().parents[3]
SUN_C = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])
POSES = {
    "facing": (np.array([0.0, -18.0, 0.0]), Rotation.from_euler("xyz", [5, -3, 4], degrees=True).as_quat()),
    "turned": (np.array([0.5, -18.7, -0.4]), Rotation.from_euler("xyz", [20, -30, 40], degrees=True).as_quat()),
}
Q_ID = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def camera():
    return CameraBlock()


@pytest.fixture(scope="module")
def pairs(camera):
    """Encoded pairs rendered by the camera block at each pose."""
    out = {}
    for name, (r, q) in POSES.items():
        y = camera.initialize(0.0, {"r_CT_C": r, "q_TC": q, "sun_C": SUN_C})
        out[name] = (y["img_left"], y["img_right"])
    return out


def _u(pair, frame=1, t_capture=0.0, **kw):
    u = dict(img_left=pair[0], img_right=pair[1], frame_count=frame, t_capture=t_capture, q_CI=Q_ID,
             omega_gyro_C=np.zeros(3), F_C=np.zeros(3), q_HI=Q_ID)
    u.update(kw)
    return u


def _guess(name, dtheta_deg=(3.0, -2.0, 2.0), dr=(0.2, 0.3, -0.1)):
    """Initial-guess parameters a few degrees and decimetres off the truth."""
    r, q = POSES[name]
    q0 = (Rotation.from_rotvec(np.deg2rad(dtheta_deg)) * Rotation.from_quat(q)).as_quat()
    return {"r_CT_C0": r + np.asarray(dr), "q_TC0": q0}


@pytest.mark.parametrize("name", sorted(POSES))
def test_rendered_pair_gives_pose_within_limits(pairs, name):
    r, q = POSES[name]
    est = VisionEstimatorBlock(_guess(name))
    y = est.initialize(0.0, _u(pairs[name]))
    # the first fix initialises the filters: valid, but labelled only once a second image confirms it
    assert y["est_valid"] and not y["meas_reliable"] and y["images_processed"] == 1, est.last_classification
    assert y["n_points"] >= 100 and y["n_model_points"] >= 100 and 0 < y["icp_residual"] <= 0.2
    assert np.linalg.norm(y["r_CT_C_est"] - r) <= 0.2
    assert np.degrees(angle_between(y["q_TC_est"], q)) <= 2.0
    est.step(0.0, 0.5, _u(pairs[name]))  # the same pair: nothing new
    y = est.step(0.5, 0.5, _u(pairs[name], frame=2, t_capture=0.5))  # the target at rest: the same view
    assert y["meas_reliable"] and y["images_processed"] == 2, est.last_classification
    assert np.degrees(angle_between(y["q_TC_est"], q)) <= 2.0


def _bad_cases(pairs):
    """Each bad pair or input (frame counter, capture time, inputs) and the expected reason."""
    good = pairs["facing"]
    black = encode_image(np.zeros((480, 640), np.uint8))
    small = encode_image(np.full((240, 320), 128, np.uint8))
    nan3 = np.array([np.nan, 0.0, 0.0])
    return {
        "empty": ({"img_left": "", "img_right": ""}, "bad image: img_left: empty"),
        "corrupt": ({"img_left": "not base64 !!"}, "bad image: img_left: not base64"),
        "not png": ({"img_right": "aGVsbG8gd29ybGQ="}, "bad image: img_right: decoded"),
        "black": ({"img_left": black, "img_right": black}, "no stereo points"),
        "wrong size": ({"img_left": small, "img_right": small}, "bad image: img_left: image of shape (240, 320)"),
        "nan q_CI": ({"q_CI": np.full(4, np.nan)}, "non-finite or invalid input"),
        "zero q_HI": ({"q_HI": np.zeros(4)}, "non-finite or invalid input"),
        "nan t_capture": ({"t_capture": float("nan")}, "non-finite or invalid input"),
        "nan F_C": ({"F_C": nan3}, "non-finite or invalid input"),
    }


def test_bad_images_and_inputs_are_flagged_and_coasted(pairs):
    params = _guess("facing")
    bad, ref = VisionEstimatorBlock(params), VisionEstimatorBlock(params)
    u0 = _u(pairs["facing"])
    bad.initialize(0.0, u0)
    ref.initialize(0.0, u0)
    for k, (case, (change, reason)) in enumerate(_bad_cases(pairs).items()):
        t = float(k)
        u = {**_u(pairs["facing"], frame=k + 2, t_capture=t), **change}
        y = bad.step(t, 1.0, u)  # never raises
        y_ref = ref.step(t, 1.0, dict(u0))  # same time line, no new image: pure prediction
        assert not y["meas_reliable"] and bad.last_classification.startswith(reason), (case, bad.last_classification)
        assert y["images_processed"] == k + 2, case  # the first image plus each bad one
        for name in ("r_CT_C_est", "q_TC_est", "omega_IT_T_est", "P_diag"):
            np.testing.assert_allclose(y[name], y_ref[name], rtol=1e-12, atol=1e-12, err_msg=case)
    # four unreliable images in a row lost the track: a good pair afterwards is acquired again,
    # and the next one confirms it (labelled)
    k += 1
    y = bad.step(float(k), 1.0, _u(pairs["facing"], frame=k + 2, t_capture=float(k)))
    assert y["est_valid"] and not y["meas_reliable"], bad.last_classification
    assert bad.last_classification == "ok (initialised, acquired)"
    y = bad.step(float(k + 1), 1.0, _u(pairs["facing"], frame=k + 3, t_capture=float(k + 1)))
    assert y["meas_reliable"], bad.last_classification


def test_valid_only_between_first_image_and_covariance_bound(pairs):
    est = VisionEstimatorBlock(_guess("facing"))
    y = est.initialize(0.0, _u(("", ""), frame=0))  # no image yet
    assert not y["est_valid"] and not y["meas_reliable"] and y["images_processed"] == 0
    np.testing.assert_allclose(y["r_CT_C_est"], _guess("facing")["r_CT_C0"])
    y = est.step(0.0, 0.5, _u(pairs["facing"], frame=1, t_capture=0.0))
    assert y["est_valid"] and not y["meas_reliable"]  # valid at once; labelled only once confirmed
    # coasting with one image only: the rate is unknown (0.05 rad/s std), so
    # the attitude std passes valid_sigma_att = 0.2 rad after about 4 s
    for k in range(1, 12):
        y = est.step(0.5 * k, 0.5, _u(pairs["facing"], frame=1))
    assert not y["est_valid"]
    # the same frame_count again is the same pair: measured once
    assert y["images_processed"] == 1 and est.last_frame_count == 1
    assert np.sqrt(y["P_diag"][6]) > 0.2


def test_latency_delays_the_estimate_and_replays_exactly(pairs):
    params = _guess("facing")
    late = VisionEstimatorBlock({**params, "latency_s": 1.0})
    now = VisionEstimatorBlock(params)
    thrust = np.array([0.01, 0.0, -0.02])
    u = _u(pairs["facing"], F_C=thrust)
    y = late.initialize(0.0, u)
    now.initialize(0.0, u)
    assert not y["est_valid"] and y["images_processed"] == 0
    y = late.step(0.0, 0.5, u)
    assert y["images_processed"] == 0
    now.step(0.0, 0.5, u)
    y = late.step(0.5, 0.5, u)  # t + dt = 1.0 = t_capture + latency: released
    y_now = now.step(0.5, 0.5, u)
    assert y["images_processed"] == 1 and y["est_valid"] and not y["meas_reliable"]
    for k in ("r_CT_C_est", "v_TC_C_est", "q_TC_est", "omega_IT_T_est", "P_diag"):
        np.testing.assert_allclose(y[k], y_now[k], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("params, match", [
    ({"icp_variant": "nearest"}, "variant"),
    ({"I_T": [1.0, 0, 0, 0, -1.0, 0, 0, 0, 1.0]}, "I_T"),
    ({"stereo_num_disparities": 40}, "num_disparities"),
    ({"m_C": -1.0, "nonsense": 1}, "nonsense"),
])
def test_bad_parameters_raise_naming_them(params, match):
    with pytest.raises(ParameterError, match=match):
        VisionEstimatorBlock(params)


def test_docs_hold_the_current_variable_table():
    doc = (REPO / "docs" / "blocks" / "estimator.md").read_text()
    assert SPEC.markdown_table() in doc
