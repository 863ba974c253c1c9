"""Camera block: timing contract, parameters, encoding."""

import numpy as np
import pytest

from rpo.blocks.errors import ParameterError
from rpo.blocks.imagecodec import decode_image
from rpo.blocks.scene.target import MeshFileError
from rpo.renderer.block import CameraBlock

U0 = {"r_CT_C": np.array([0.0, -18.0, 0.0]), "q_TC": np.array([0.0, 0.0, 0.0, 1.0]),
      "sun_C": np.array([0.3, 1.0, 0.5])}


@pytest.fixture(scope="module")
def block():
    return CameraBlock({"seed": 4})


def test_initialize_renders_first_frame_at_t0(block, renderer):
    y = block.initialize(2.5, U0)
    assert y["frame_count"] == 1 and y["t_capture"] == 2.5 and y["target_in_fov"] is True
    left = decode_image(y["img_left"])
    np.testing.assert_array_equal(left, block.last_frame.left)
    # the same as a direct render with the same seed and frame index 0
    direct = block.renderer.render(U0["r_CT_C"], U0["q_TC"], U0["sun_C"], frame=0)
    np.testing.assert_array_equal(decode_image(y["img_right"]), direct.right)


def test_step_captures_held_input_at_step_start(block):
    y0 = block.initialize(0.0, U0)
    u1 = dict(U0, r_CT_C=np.array([1.0, -18.0, 0.5]))
    assert block.step(0.0, 5.0, U0) is y0  # the first step keeps the picture taken at t0
    y = block.step(5.0, 5.0, u1)
    assert y["frame_count"] == 2 and y["t_capture"] == 5.0
    direct = block.renderer.render(u1["r_CT_C"], u1["q_TC"], u1["sun_C"], frame=1)
    np.testing.assert_array_equal(decode_image(y["img_left"]), direct.left)
    y = block.step(10.0, 5.0, dict(U0, r_CT_C=np.array([0.0, 18.0, 0.0])))  # target behind
    assert y["frame_count"] == 3 and y["t_capture"] == 10.0 and y["target_in_fov"] is False
    assert decode_image(y["img_left"]).max() <= 6


@pytest.mark.parametrize("params", [{"hfov_deg": 0.0}, {"hfov_deg": -35.0}, {"baseline": 0.0},
                                    {"baseline": -0.4}, {"width": 0}, {"image_codec": "jpeg"}])
def test_bad_parameters_raise(params):
    with pytest.raises(ParameterError):
        CameraBlock(params)


def test_bad_mesh_file_raises_clearly(tmp_path):
    with pytest.raises(MeshFileError, match="not found"):
        CameraBlock({"target": str(tmp_path / "nope.obj")})
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"\x00\x01 garbage")
    with pytest.raises(MeshFileError, match="bad.ply"):
        CameraBlock({"target": str(bad)})


def test_seed_changes_noise_only():
    a = CameraBlock({"seed": 1})
    b = CameraBlock({"seed": 2})
    a.initialize(0.0, U0)
    b.initialize(0.0, U0)
    diff = a.last_frame.left.astype(int) - b.last_frame.left
    assert np.any(diff != 0) and np.abs(diff).max() <= 8


def test_zero_sun_vector_renders_an_eclipse_not_an_error(block):
    lit = block.renderer.render(U0["r_CT_C"], U0["q_TC"], U0["sun_C"], frame=0)
    dark = block.renderer.render(U0["r_CT_C"], U0["q_TC"], np.zeros(3), frame=0)
    on_target = lit.mask
    assert dark.left[on_target].mean() < 0.5 * lit.left[on_target].mean()  # Earth albedo only
    np.testing.assert_array_equal(dark.mask, lit.mask)  # same geometry


def test_png_codec_carries_the_same_pixels_as_the_default_raw():
    raw = CameraBlock({"seed": 4}).initialize(0.0, U0)
    png = CameraBlock({"seed": 4, "image_codec": "png"}).initialize(0.0, U0)
    assert raw["img_left"].startswith("rpoimg1:u8:480x640:") and not png["img_left"].startswith("rpoimg1:")
    for side in ("img_left", "img_right"):
        np.testing.assert_array_equal(decode_image(raw[side]), decode_image(png[side]))

