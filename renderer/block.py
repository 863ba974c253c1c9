"""The stereo camera block: pose and sun in, encoded images out, every step.

Timing (the contract the master relies on): the camera takes one picture per
call. ``initialize(t0, u)`` renders the first frame from the inputs at t0;
``step(t, dt, u)`` renders the pose held as input over ``[t, t + dt]`` and
reports it as **captured at t** (``t_capture = t``), available from
``t + dt`` on. In the systems its step is 5 s, so it renders once per 5 s.
"Captured at t" holds when the camera steps before the dynamics in the tick:
the closed loop's order, and the explicit stepping order of the open systems
(docs/architecture.md, order within a tick).

Images leave as ``String`` values, 8-bit grey, lossless, in the codec the
``image_codec`` parameter names (:mod:`rpo.blocks.imagecodec`: ``raw``, the
default, or base64 ``png``; timings in ``bench/bench_codec.py``). A target outside the field of view or
behind the cameras gives valid black images with ``target_in_fov`` False.

Exposure: fixed (``exposure``) or, with ``auto_exposure``, metered on each
picture of the target (:func:`rpo.renderer.lighting.metered_exposure`: the
``ae_percentile`` of the target's radiance mapped to ``ae_target_dn``,
within ``exposure_min``..``exposure_max``, at most ``ae_max_step`` times the
previous picture's); the ``exposure_used`` output says which was used (the
parameter ``exposure`` keeps its name, so the output has another). The Sun in
or near the field shows as a saturated disk with glare
(:mod:`rpo.renderer.glare`) and ``sun_in_fov`` says it is in the field.
"""

from __future__ import annotations

from typing import Any

from rpo.blocks.errors import ParameterError
from rpo.blocks.imagecodec import CODECS, encode_image
from rpo.blocks.ports import Block, BlockSpec, Param, Port
from rpo.blocks.scene.rig import StereoRig
from rpo.blocks.scene.target import target_from_spec
from rpo.renderer.lighting import Sensor
from rpo.renderer.render import Renderer, StereoFrame

#: Off by default: on, the nominal closed loop and scenario A came out worse (docs/renderer.md,
#: "Auto-exposure and the Sun"); switch it on for off-nominal lighting (backlit, grazing).
AUTO_EXPOSURE = False

SPEC = BlockSpec(
    name="camera",
    doc="CPU stereo camera: renders the target (MLI, sun, Earth albedo) and outputs lossless image text.",
    inputs=(
        Port("r_CT_C", "m", 3, "chaser->target position in {C}", default=(0.0, -18.0, 0.0)),
        Port("q_TC", "1", 4, "attitude of {T} relative to {C} (D_TC), scalar-last", default=(0.0, 0.0, 0.0, 1.0)),
        Port("sun_C", "1", 3, "unit vector toward the Sun in {C}", default=(0.0, 1.0, 0.0)),
    ),
    outputs=(
        Port("img_left", "1", 1, "left image, 8-bit grey, lossless text (image_codec)", default="", kind="string"),
        Port("img_right", "1", 1, "right image, 8-bit grey, lossless text (image_codec)", default="", kind="string"),
        Port("frame_count", "1", 1, "images taken so far (1 after initialisation)", default=0, kind="integer"),
        Port("t_capture", "s", 1, "capture time of the current images"),
        Port("target_in_fov", "1", 1, "target covers >= 1 pixel in both images", default=False, kind="boolean"),
        Port("exposure_used", "1", 1, "relative exposure of the current images (metered with auto_exposure)",
             default=0.9),
        Port("sun_in_fov", "1", 1, "the Sun's direction lies in the left or right field of view", default=False,
             kind="boolean"),
    ),
    params=(
        Param("width", "px", 1, 640, "image width", kind="integer", lower=2),
        Param("height", "px", 1, 480, "image height", kind="integer", lower=2),
        Param("hfov_deg", "deg", 1, 35.0, "full horizontal field of view", positive=True, upper=179.0),
        Param("baseline", "m", 1, 0.4, "stereo baseline along x_K", positive=True),
        Param("noise", "DN", 1, 1.0, "read noise standard deviation", lower=0.0),
        Param("exposure", "1", 1, 0.9, "relative exposure (1: white face lit head-on = 255 DN); with "
              "auto_exposure the first picture's start", positive=True),
        Param("auto_exposure", "1", 1, AUTO_EXPOSURE, "meter the exposure on each picture of the target",
              kind="boolean"),
        Param("ae_target_dn", "DN", 1, 200.0, "grey level the metered percentile is mapped to", positive=True,
              upper=255.0),
        Param("ae_percentile", "1", 1, 99.0, "metered percentile of the target's radiance [%]", positive=True,
              upper=100.0),
        Param("exposure_min", "1", 1, 0.05, "lowest auto-exposure", positive=True),
        Param("exposure_max", "1", 1, 50.0, "highest auto-exposure", positive=True),
        Param("ae_max_step", "1", 1, 4.0, "largest exposure ratio between successive pictures", lower=1.0),
        Param("samples", "1", 1, 0, "sub-samples per pixel side, averaged as a sensor pixel integrates light; "
              "0: by range (1 up to 25 m, 3 beyond)", kind="integer", lower=0, upper=8),
        Param("seed", "1", 1, 0, "read-noise seed (frame k uses stream (seed, k))", kind="integer", lower=0),
        Param("target", "1", 1, "", "target mesh file (OBJ/STL/GLB/PLY) in {T}; '' = default satellite",
              kind="string"),
        Param("target_scale", "1", 1, 1.0, "mesh file units -> m", positive=True),
        Param("image_codec", "1", 1, "raw", "image text codec: 'raw' (header + base64 pixels, fast) or "
              "'png' (base64 PNG, viewable); both lossless", kind="string"),
    ),
)


class CameraBlock(Block):
    """Stereo camera block (module docstring for the timing contract).

    Parameters
    ----------
    params : mapping, optional
        Values for :data:`SPEC` parameters; a missing or unreadable mesh file
        raises :class:`rpo.blocks.scene.target.MeshFileError`, bad numbers
        :class:`rpo.blocks.errors.ParameterError`.
    """

    spec = SPEC

    def __init__(self, params: dict[str, Any] | None = None) -> None:
        super().__init__(params)
        p = self.params
        self.rig = StereoRig(p["width"], p["height"], p["hfov_deg"], p["baseline"])
        self.renderer = Renderer(target_from_spec(p["target"], p["target_scale"]), self.rig, _sensor(p),
                                 samples=p["samples"])
        if p["image_codec"] not in CODECS:
            raise ParameterError(f"camera: image_codec must be one of {CODECS}, got {p['image_codec']!r}")
        self.codec = p["image_codec"]
        self.frame_count = 0
        self.last_frame: StereoFrame | None = None

    def initialize(self, t0: float, u: dict[str, Any]) -> dict[str, Any]:
        """Reset the counter and take the first picture at ``t0``."""
        self.frame_count = 0
        self.renderer.reset()
        self._last = self._capture(t0, u)
        return self._last

    def step(self, t: float, dt: float, u: dict[str, Any]) -> dict[str, Any]:
        """Picture of the pose held over ``[t, t + dt]``, captured at ``t``.

        The step that starts at the capture time of the picture already taken
        (the first step, at ``t0``) keeps that picture: one picture per instant.
        """
        if abs(t - self._last["t_capture"]) > 1e-9:
            self._last = self._capture(t, u)
        return self._last

    def _capture(self, t: float, u: dict[str, Any]) -> dict[str, Any]:
        frame = self.renderer.render(u["r_CT_C"], u["q_TC"], u["sun_C"], frame=self.frame_count)
        self.frame_count += 1
        self.last_frame = frame
        return {"img_left": encode_image(frame.left, self.codec), "img_right": encode_image(frame.right, self.codec),
                "frame_count": self.frame_count, "t_capture": float(t), "target_in_fov": frame.in_fov,
                "exposure_used": float(frame.exposure), "sun_in_fov": bool(frame.sun_in_fov)}


def _sensor(p: dict[str, Any]) -> Sensor:
    """The sensor model of the camera parameters ``p``."""
    return Sensor(exposure=p["exposure"], read_noise=p["noise"], seed=p["seed"], auto_exposure=bool(p["auto_exposure"]),
                  ae_target_dn=p["ae_target_dn"], ae_percentile=p["ae_percentile"], exposure_min=p["exposure_min"],
                  exposure_max=p["exposure_max"], ae_max_step=p["ae_max_step"])
