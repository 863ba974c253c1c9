"""Parameters of the area-based stereo matching (:mod:`rpo.blocks.estimator.stereo`).

Kept apart from the matching code so that the frozen, validated record can be
read on its own: every default is the measured best trade-off
(``bench/bench_stereo.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

from rpo.blocks.errors import ParameterError

__all__ = ["PREFILTERS", "StereoConfig"]

PREFILTERS = ("xsobel", "log", "normalized")


@dataclass(frozen=True)
class StereoConfig:
    """Parameters of :func:`rpo.blocks.estimator.stereo.stereo_points` (defaults: the measured best trade-off).

    Parameters
    ----------
    window : int
        SAD window side 2 N1 + 1 = 2 N2 + 1 [px], odd, 5..51 (paper: 17, eq. 1).
    num_disparities : int
        Disparity search range [px], a positive multiple of 16.
    min_disparity : int
        Smallest disparity searched [px].
    prefilter : str
        ``"xsobel"`` (StereoBM's x-Sobel), ``"log"`` (the paper's LoG, applied
        here, then BM's normalised response is off) or ``"normalized"`` (BM's
        local normalisation of the raw image).
    log_sigma : float
        LoG Gaussian sigma [px] (``prefilter="log"``).
    log_gain : float
        LoG output gain around grey 128; too strong saturates uint8 and hurts.
    prefilter_cap : int
        StereoBM pre-filter clip, 1..63.
    texture_threshold : int
        StereoBM texture threshold (sum of |pre-filtered| in the window).
    uniqueness_ratio : int
        StereoBM uniqueness ratio [%]: the SAD minimum must beat every other
        disparity (beyond +-1 px) by this margin: a sharp-minimum mask.
    lr_max_diff : float
        Left-right consistency tolerance [px]; negative disables the check.
    median_ksize : int
        Median filter size on the disparity map, 0 (off), 3 or 5.
    log_energy_min : float
        Minimum mean |LoG| of the left image over the window [grey levels];
        0 disables (texture mask beyond OpenCV).
    dark_threshold : int
        Dark-sky gate: left pixels darker than this grey level are dropped
        (with ``relative_gates``: its upper bound).
    relative_gates : bool
        Scale the dark gate, texture threshold and LoG-energy mask to the
        left image's bright level (:mod:`rpo.blocks.estimator.image_quality`).
    dark_fraction : float
        Relative dark gate: this share of the bright level, in [0, 1).
    max_saturated : float
        Refuse a pair with more than this share of saturated pixels (the Sun
        or its glare in view), in [0, 1] (1: never).
    z_min, z_max : float
        Depth gate along the boresight z_K [m] (3-D position thresholding).
    thin_fraction : float
        Fraction of valid points kept (paper: 1/30), in (0, 1].
    max_points : int
        Point budget after thinning (0: no cap).
    seed : int
        Seed of the random thinning (reproducible).
    subpixel_refine : bool
        Refine BM's disparities to the continuous window-SSD minimum.
    subpixel_sigma : float
        Gaussian pre-smoothing of that refinement [px], >= 0.
    """

    window: int = 17
    num_disparities: int = 48
    min_disparity: int = 0
    prefilter: str = "xsobel"
    log_sigma: float = 0.7
    log_gain: float = 0.5
    prefilter_cap: int = 31
    texture_threshold: int = 10
    uniqueness_ratio: int = 10
    lr_max_diff: float = 1.0
    median_ksize: int = 5
    log_energy_min: float = 0.0
    dark_threshold: int = 8
    relative_gates: bool = True
    dark_fraction: float = 0.05
    max_saturated: float = 0.01
    z_min: float = 1.0
    z_max: float = 60.0
    thin_fraction: float = 1.0 / 30.0
    max_points: int = 2000
    seed: int = 0
    subpixel_refine: bool = True
    subpixel_sigma: float = 1.0

    def __post_init__(self) -> None:
        problems = []
        if self.window % 2 != 1 or not 5 <= self.window <= 51:
            problems.append(f"window={self.window} (odd, 5..51)")
        if self.num_disparities <= 0 or self.num_disparities % 16:
            problems.append(f"num_disparities={self.num_disparities} (positive multiple of 16)")
        if self.prefilter not in PREFILTERS:
            problems.append(f"prefilter={self.prefilter!r} (one of {PREFILTERS})")
        if not 1 <= self.prefilter_cap <= 63:
            problems.append(f"prefilter_cap={self.prefilter_cap} (1..63)")
        if self.median_ksize not in (0, 3, 5):
            problems.append(f"median_ksize={self.median_ksize} (0, 3 or 5)")
        if not 0.0 < self.z_min < self.z_max:
            problems.append(f"z_min={self.z_min}, z_max={self.z_max} (0 < z_min < z_max)")
        if not 0.0 < self.thin_fraction <= 1.0:
            problems.append(f"thin_fraction={self.thin_fraction} (in (0, 1])")
        if self.max_points < 0 or self.log_sigma <= 0 or self.uniqueness_ratio < 0 or self.subpixel_sigma < 0:
            problems.append("max_points, log_sigma, uniqueness_ratio, subpixel_sigma must be non-negative"
                            " (log_sigma > 0)")
        if not (0.0 <= self.dark_fraction < 1.0 and 0.0 <= self.max_saturated <= 1.0):
            problems.append(f"dark_fraction={self.dark_fraction} (in [0, 1)), max_saturated={self.max_saturated}"
                            " (in [0, 1])")
        if problems:
            raise ParameterError("StereoConfig: " + "; ".join(problems))
