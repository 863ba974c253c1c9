"""The replay camera: a folder of recorded stereo pairs in place of the CG camera.

Same image outputs as the CG camera (:mod:`rpo.renderer.block`), so it drops
into any system where the camera was. At ``initialize(t0)`` and at every
``step(t, dt)`` it publishes the pair whose capture time is the latest
``<= t`` (index times minus ``time_offset``); ``frame_count`` is that pair's
position in the index plus one (0 before the first capture, with empty image
strings), so the estimator measures each pair once. After the last pair:
``at_end="hold"`` keeps it; ``at_end="stop"`` refuses the first step that
starts after it (``fmi2Discard`` with a message; ``rpo run`` and ``rpo.run``
end the run at that time instead, see :func:`end_of_sequence`).

Pairs are rectified onto the calibration's ideal rig when the calibration is
not already ideal (:class:`~rpo.blocks.scene.calibration.Rectifier`); a CG
recording has an ideal one, so its pairs pass through bit for bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpo.blocks.errors import ParameterError
from rpo.blocks.imagecodec import CODECS, encode_image
from rpo.blocks.ports import Block, BlockSpec, Param, Port
from rpo.blocks.replay.sequence import Sequence, SequenceError, load_pair, read_sequence
from rpo.blocks.scene.calibration import Rectifier

_TOL = 1e-9  # [s] a capture time equal to t within round-off counts as <= t

SPEC = BlockSpec(
    name="replay",
    doc="Replay camera: recorded stereo pairs from a folder (index.csv, calibration, PNG), rectified, "
        "as lossless image text.",
    outputs=(
        Port("img_left", "1", 1, "left image, 8-bit grey, rectified, lossless text (image_codec)", default="",
             kind="string"),
        Port("img_right", "1", 1, "right image, 8-bit grey, rectified, lossless text (image_codec)", default="",
             kind="string"),
        Port("frame_count", "1", 1, "position of the current pair in the index + 1 (0: none yet)", default=0,
             kind="integer"),
        Port("t_capture", "s", 1, "capture time of the current pair (index time - time_offset)"),
        Port("target_in_fov", "1", 1, "the index's target_in_fov (True without that column)", default=False,
             kind="boolean"),
        Port("truth_known", "1", 1, "the index gives r_CT_C and q_TC for the current pair", default=False,
             kind="boolean"),
        Port("r_CT_C", "m", 3, "true chaser->target position in {C} from the index (0 if unknown)"),
        Port("q_TC", "1", 4, "true q_TC from the index, scalar-last (identity if unknown)",
             default=(0.0, 0.0, 0.0, 1.0)),
        Port("sun_C", "1", 3, "Sun direction in {C} from the index (0 if unknown)"),
    ),
    params=(
        Param("folder", "1", 1, "", "replay folder with index.csv (docs/images.md); '' = none, the first "
              "step fails", kind="string"),
        Param("calibration", "1", 1, "", "calibration file; '' = the folder's calibration.yaml/.json",
              kind="string"),
        Param("at_end", "1", 1, "hold", "after the last pair: 'hold' it or 'stop' the run", kind="string"),
        Param("time_offset", "s", 1, 0.0, "subtracted from the index's capture times (lab clocks)"),
        Param("image_codec", "1", 1, "raw", "image text codec: 'raw' or 'png' (rpo.blocks.imagecodec)",
              kind="string"),
    ),
)


class ReplayBlock(Block):
    """Replay camera block (module docstring for the timing contract).

    Parameters
    ----------
    params : mapping, optional
        Values for :data:`SPEC` parameters; a bad folder, index or
        calibration raises :class:`~rpo.blocks.replay.sequence.SequenceError`
        or :class:`~rpo.blocks.scene.calibration.CalibrationError` (one line
        naming the file).
    """

    spec = SPEC

    def __init__(self, params: dict[str, Any] | None = None) -> None:
        super().__init__(params)
        p = self.params
        problems = [f"{k} must be one of {v}, got {p[k]!r}" for k, v in
                    (("at_end", ("hold", "stop")), ("image_codec", CODECS)) if p[k] not in v]
        if problems:
            raise ParameterError("block replay: " + "; ".join(problems))
        self.sequence: Sequence | None = read_sequence(p["folder"], p["calibration"]) if p["folder"] else None
        self.rectifier = None
        if self.sequence is not None and not self.sequence.calibration.is_ideal:
            self.rectifier = Rectifier(self.sequence.calibration)
        self.times = self.sequence.times - p["time_offset"] if self.sequence else np.empty(0)
        self.index = -1

    def initialize(self, t0: float, u: dict[str, Any]) -> dict[str, Any]:
        """Publish the pair captured latest at or before ``t0`` (none: empty images)."""
        self.index = -1
        self._out = self._publish(-1)
        return self._select(t0)

    def step(self, t: float, dt: float, u: dict[str, Any]) -> dict[str, Any]:
        """Publish the pair captured latest at or before ``t``."""
        if self.sequence is None:
            raise SequenceError("replay: folder is '' (set replay.folder to a folder of stereo pairs, "
                                "docs/images.md)")
        if self.params["at_end"] == "stop" and t > self.times[-1] + _TOL and self.index == len(self.times) - 1:
            raise SequenceError(f"replay: end of the sequence ({len(self.times)} pairs, the last captured at "
                                f"{self.times[-1]:.6g} s); at_end='stop' ends the run here")
        return self._select(t)

    def _select(self, t: float) -> dict[str, Any]:
        k = int(np.searchsorted(self.times, t + _TOL, side="right")) - 1
        if k != self.index:
            self.index, self._out = k, self._publish(k)
        return self._out

    def _publish(self, k: int) -> dict[str, Any]:
        if k < 0:
            return {"img_left": "", "img_right": "", "frame_count": 0, "t_capture": 0.0, "target_in_fov": False,
                    "truth_known": False, "r_CT_C": np.zeros(3), "q_TC": np.array([0.0, 0.0, 0.0, 1.0]),
                    "sun_C": np.zeros(3)}
        frame = self.sequence.frames[k]
        left, right = load_pair(frame, self.sequence.calibration)
        if self.rectifier is not None:
            left, right = self.rectifier.rectify(left, right)
        codec, truth = self.params["image_codec"], frame.truth
        return {"img_left": encode_image(left, codec), "img_right": encode_image(right, codec),
                "frame_count": k + 1, "t_capture": float(self.times[k]),
                "target_in_fov": True if frame.target_in_fov is None else frame.target_in_fov,
                "truth_known": "r_CT_C" in truth and "q_TC" in truth,
                "r_CT_C": truth.get("r_CT_C", np.zeros(3)),
                "q_TC": truth.get("q_TC", np.array([0.0, 0.0, 0.0, 1.0])),
                "sun_C": truth.get("sun_C", np.zeros(3))}


def end_of_sequence(params: dict[str, Any]) -> float | None:
    """When a replay with ``at_end="stop"`` has nothing more to show [s].

    Parameters
    ----------
    params : dict
        The replay component's parameter values (``folder``, ``calibration``,
        ``at_end``, ``time_offset``).

    Returns
    -------
    float or None
        The last capture time in simulation time; ``None`` for
        ``at_end="hold"`` or no folder.
    """
    p = SPEC.resolve_params(params)
    if p["at_end"] != "stop" or not p["folder"]:
        return None
    return float(read_sequence(p["folder"], p["calibration"]).times[-1] - p["time_offset"])
