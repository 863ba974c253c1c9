"""One image pair -> one pose measurement: decode, front surface, stereo, ICP.

Terui Fig. 4: the predicted measurement of the filters ``Y(k+1|k)`` (here the
predicted ``q_TC`` and ``r_CT_C`` at the capture time) selects the
front-surface model, the image region to match and ICP's pre-alignment.
Nothing here raises on bad data: an unusable pair gives a measurement with
``ok=False`` and the reason (the filters then coast).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Iterator

import numpy as np

from rpo.blocks.errors import PortError
from rpo.blocks.estimator.acquisition import Acquisition, AcquisitionConfig
from rpo.blocks.estimator.direct import refine_direct
from rpo.blocks.estimator.fit_covariance import fit_attitude_covariance
from rpo.blocks.estimator.front_surface import FrontSurface, FrontSurfaceModel
from rpo.blocks.estimator.icp import IcpConfig, IcpResult
from rpo.blocks.estimator.registration import register
from rpo.blocks.estimator.reliability import ReliabilityConfig, classify_fit, classify_icp
from rpo.blocks.estimator.stereo import StereoConfig, StereoResult, stereo_points
from rpo.blocks.estimator.stereo_roi import disparities_for, nearest_depth
from rpo.blocks.imagecodec import decode_image


#: [m] predicted nearest depth beyond which the far SAD window applies: there the bus's faces are only
#: a few 17 px windows wide, and a window straddling a crease mixes two depths (docs/blocks/vision.md,
#: "Window size"); nearer, the paper's 17 px stays (at 6-8 m a face that fills the view slid 0.18 m
#: sideways in one acquisition of 8 with 13 px, 0.03 m with 17 px)
FAR_RANGE_M = 20.0


@dataclass(frozen=True)
class ImageMeasurement:
    """ICP pose of one image pair and its diagnostics.

    Attributes
    ----------
    t_capture : float
        Capture time of the pair [s].
    ok : bool
        Checks 1-4 of :mod:`rpo.blocks.estimator.reliability` passed.
    reason : str
        ``"ok"`` or the first failed check.
    r_CT_C : (3,) ndarray
        Measured chaser->target position in {C} [m] (the prediction if not ok).
    q_TC : (4,) ndarray
        Measured quaternion {C}->{T}, scalar-last (the prediction if not ok).
    n_points, n_model_points, iterations : int
        Stereo points given to ICP, front-surface points, ICP iterations.
    residual : float
        ICP RMS residual [m], NaN if ICP did not run.
    timings_ms : dict
        Wall time of ``decode``, ``front_surface``, ``stereo``, ``icp`` [ms]
        (and ``acquisition`` for an acquired image).
    kind : str
        How it was measured: ``"track"`` (from the prediction), ``"acquire"``
        (global acquisition) or ``"rate"`` (acquired to fix the rate,
        :mod:`rpo.blocks.estimator.track`).
    R_att : (3, 3) ndarray or None
        The fit's attitude noise covariance in {T} [rad^2] from its
        point-to-plane Hessian (:mod:`rpo.blocks.estimator.fit_covariance`);
        None when not ok or not available (the filters then use their range law).
    """

    t_capture: float
    ok: bool
    reason: str
    r_CT_C: np.ndarray
    q_TC: np.ndarray
    n_points: int = 0
    n_model_points: int = 0
    iterations: int = 0
    residual: float = float("nan")
    timings_ms: dict = field(default_factory=dict)
    kind: str = "track"
    R_att: np.ndarray | None = None


class MeasurementPipeline:
    """Stereo, front-surface model and ICP, prepared once per block.

    Parameters
    ----------
    model : TargetModel
        Target model in {T} (the renderer's, one source of truth).
    rig : StereoRig
        Camera geometry (must match the camera block).
    stereo : StereoConfig
        Stereo matching configuration.
    icp_config : IcpConfig
        ICP configuration.
    reliability : ReliabilityConfig
        Thresholds of checks 2-4.
    n_model_samples, n_model_points : int
        Model samples drawn once; front-surface points per image.
    use_roi : bool
        Match only the predicted target region of the left image.
    seed : int
        Seed of the model sampling.
    auto_disparities : bool
        Size the disparity search of each image from the predicted range
        (:func:`rpo.blocks.estimator.stereo_roi.disparities_for`) instead of
        ``stereo.num_disparities``.
    acquisition : AcquisitionConfig
        Parameters of the global acquisition (:meth:`acquire`).
    far_window : int
        With ``auto_disparities``: the SAD window when the predicted nearest
        depth is beyond ``FAR_RANGE_M`` (0: ``stereo.window`` everywhere).
    direct_range : float
        Beyond this range of the ICP fit [m] the pose is refined by
        :func:`rpo.blocks.estimator.direct.refine_direct` (0: never).
    """

    def __init__(self, model: Any, rig: Any, stereo: StereoConfig, icp_config: IcpConfig,
                 reliability: ReliabilityConfig, n_model_samples: int = 30000, n_model_points: int = 1000,
                 use_roi: bool = True, seed: int = 0, auto_disparities: bool = False,
                 acquisition: AcquisitionConfig = AcquisitionConfig(), far_window: int = 0,
                 direct_range: float = 0.0) -> None:
        self.rig, self.stereo, self.icp_config, self.reliability = rig, stereo, icp_config, reliability
        self.front = FrontSurfaceModel(model, n_model_samples, seed=seed)
        self.n_model_points, self.use_roi, self.seed = int(n_model_points), bool(use_roi), int(seed)
        self.auto_disparities, self.far_window = bool(auto_disparities), int(far_window)
        self.direct_range = float(direct_range)
        self.acquisition = Acquisition(model, rig, icp_config, self.front, acquisition, seed)

    def decode(self, img_left: Any, img_right: Any) -> tuple[np.ndarray, np.ndarray]:
        """Both images as (height, width) uint8 arrays; PortError naming the problem."""
        out = []
        for name, text in (("img_left", img_left), ("img_right", img_right)):
            img = decode_image(text, name) if isinstance(text, (str, bytes)) else np.asarray(text)
            if img.shape != (self.rig.height, self.rig.width):
                raise PortError(f"{name}: image of shape {img.shape}, the rig is "
                                f"{self.rig.height}x{self.rig.width}")
            if img.dtype != np.uint8:
                raise PortError(f"{name}: expected 8-bit grey, got {img.dtype}")
            out.append(img)
        return out[0], out[1]

    def measure(self, t_capture: float, img_left: Any, img_right: Any,
                q_TC_pred: np.ndarray, r_CT_C_pred: np.ndarray) -> ImageMeasurement:
        """Measure the pose in one pair, pre-aligned at the predicted pose.

        Parameters
        ----------
        t_capture : float
            Capture time [s].
        img_left, img_right : str or (H, W) uint8 ndarray
            Encoded (rpo.blocks.imagecodec text) or decoded images.
        q_TC_pred : (4,) ndarray
            Predicted quaternion {C}->{T} at ``t_capture``.
        r_CT_C_pred : (3,) ndarray
            Predicted chaser->target position in {C} at ``t_capture`` [m].

        Returns
        -------
        ImageMeasurement
            Never raises for bad images or failed matching.

        Notes
        -----
        The stages :meth:`decode`, :meth:`front_surface`, :meth:`match` and
        :meth:`register_points` run in that order; each one that completes
        adds its wall time to ``timings_ms`` and the first that fails ends the
        measurement with its reason.
        """
        q0, r0 = np.asarray(q_TC_pred, float), np.asarray(r_CT_C_pred, float)
        ms: dict[str, float] = {}

        def failed(reason: str, **kw: Any) -> ImageMeasurement:
            return ImageMeasurement(t_capture, False, reason, r0.copy(), q0.copy(), timings_ms=ms, **kw)

        try:
            with _stopwatch(ms, "decode"):
                left, right = self.decode(img_left, img_right)
        except PortError as exc:
            return failed(f"bad image: {exc}")
        with _stopwatch(ms, "front_surface"):
            surf = self.front_surface(q0, r0)
        if surf.n_points < self.icp_config.min_points:
            return failed(f"no model surface visible at the predicted pose ({surf.n_points} points)")
        try:
            with _stopwatch(ms, "stereo"):
                st = self.match(left, right, surf, self.nearest_depth(q0, r0))
        except PortError as exc:
            return failed(f"bad image: {exc}")
        counts = dict(n_points=st.n_points, n_model_points=surf.n_points)
        if st.n_points == 0:
            return failed("no stereo points (empty or untextured image)", **counts)
        with _stopwatch(ms, "icp"):
            res, front = register(st.points_C, self.front, self.rig, q0, r0, self.icp_config,
                                  self.n_model_points, passes=2, first_front=surf)
            range_m = float(np.linalg.norm(res.r_CT_C))
            verdict = classify_icp(res.ok, res.reason, res.n_used, res.residual, self.reliability, range_m)
            if verdict.reliable and self.direct_range and range_m > self.direct_range:
                refined = refine_direct(left, right, self.front, self.rig, res.q_TC, res.r_CT_C)
                if refined.ok:  # the fit covariance below is then taken at the refined pose
                    res = replace(res, q_TC=refined.q_TC, r_CT_C=refined.r_CT_C)
            R_att = fit_attitude_covariance(st.points_C, res.q_TC, res.r_CT_C, front.points_T, front.normals_T,
                                            self.icp_config) if verdict.reliable else None
            if verdict.reliable:
                verdict = classify_fit(R_att, self.reliability, range_m)
        return ImageMeasurement(t_capture, verdict.reliable, verdict.reason, res.r_CT_C.copy(), res.q_TC.copy(),
                                iterations=res.iterations, residual=float(res.residual), timings_ms=ms, R_att=R_att,
                                **counts)

    def front_surface(self, q_TC: np.ndarray, r_CT_C: np.ndarray) -> FrontSurface:
        """Model points visible from the camera at a pose.

        Parameters
        ----------
        q_TC : (4,) ndarray
            Quaternion {C}->{T}, scalar-last.
        r_CT_C : (3,) ndarray
            Chaser->target position in {C} [m].

        Returns
        -------
        FrontSurface
            ``n_model_points`` points with normals in {T} and their image region.
        """
        return self.front.visible(q_TC, r_CT_C, self.rig, self.n_model_points, seed=self.seed)

    def nearest_depth(self, q_TC: np.ndarray, r_CT_C: np.ndarray) -> float:
        """Depth z_K of the target's nearest vertex at a pose [m] (sizes the disparity search).

        Parameters
        ----------
        q_TC : (4,) ndarray
            Quaternion {C}->{T}, scalar-last.
        r_CT_C : (3,) ndarray
            Chaser->target position in {C} [m].
        """
        return nearest_depth(self.front.vertices_T, q_TC, r_CT_C, self.rig)

    def match(self, left: np.ndarray, right: np.ndarray, surface: FrontSurface | None,
              z_near: float | None = None) -> StereoResult:
        """Stereo points of a decoded pair, in the surface's image region when ``use_roi``.

        Parameters
        ----------
        left, right : (H, W) uint8 ndarray
            Decoded left and right images.
        surface : FrontSurface or None
            Front surface at the predicted pose (its ``roi`` bounds the
            matching); None matches the whole image.
        z_near : float, optional
            Predicted depth of the target's nearest point [m]: with
            ``auto_disparities`` it sizes the disparity search.

        Returns
        -------
        StereoResult
            Points in {C} [m]; PortError propagates for unusable images.
        """
        config = self.stereo
        if self.auto_disparities and z_near is not None:
            # the target's pixel count falls as 1/z^2: keep as many points beyond 20 m as at 20 m
            thin = min(1.0, config.thin_fraction * max(1.0, (z_near / 20.0) ** 2))
            config = replace(config, num_disparities=disparities_for(z_near, self.rig), thin_fraction=thin)
            if self.far_window and z_near > FAR_RANGE_M:
                config = replace(config, window=self.far_window)
        roi = surface.roi if self.use_roi and surface is not None else None
        return stereo_points(left, right, self.rig, config, roi=roi)

    def acquire(self, t_capture: float, img_left: Any, img_right: Any, q_TC_prior: np.ndarray,
                r_CT_C_prior: np.ndarray, kind: str = "acquire", within_deg: float | None = None) -> ImageMeasurement:
        """Measure a pair with no trusted prior: global acquisition, then :meth:`measure`.

        Parameters
        ----------
        t_capture : float
            Capture time [s].
        img_left, img_right : str or (H, W) uint8 ndarray
            Encoded or decoded images.
        q_TC_prior : (4,) ndarray
            Prior quaternion {C}->{T} (one hypothesis among those covering SO(3)).
        r_CT_C_prior : (3,) ndarray
            Prior position in {C} [m]: only its range is used, to size the
            disparity search (the position comes from the stereo points).
        kind : str
            Recorded in the measurement (``"acquire"`` or ``"rate"``).
        within_deg : float, optional
            Only poses within this angle of the prior [deg] (the target's
            reach since the last fix, :meth:`Acquisition.acquire`).

        Returns
        -------
        ImageMeasurement
            The tracking measurement from the acquired pose, or ``ok=False``
            with the acquisition's reason (ambiguous, too few points).
        """
        q0, r0 = np.asarray(q_TC_prior, float), np.asarray(r_CT_C_prior, float)
        ms: dict[str, float] = {}
        try:
            with _stopwatch(ms, "acquisition"):
                left, right = self.decode(img_left, img_right)
                # the prior range may be metres off: search from 3 m nearer than its nearest point
                z_near = max(float(np.linalg.norm(r0)) - self.front.radius - 3.0, 1.0)
                st = self.match(left, right, None, z_near if self.auto_disparities else None)
                found = self.acquisition.acquire(st.points_C, q0, r0, within_deg)
        except PortError as exc:
            return ImageMeasurement(t_capture, False, f"bad image: {exc}", r0.copy(), q0.copy(), timings_ms=ms,
                                    kind=kind)
        if not found.ok:
            return ImageMeasurement(t_capture, False, f"acquisition: {found.reason}", found.r_CT_C.copy(),
                                    found.q_TC.copy(), n_points=st.n_points, timings_ms=ms, kind=kind)
        m = self.measure(t_capture, left, right, found.q_TC, found.r_CT_C)
        return replace(m, kind=kind, timings_ms={**ms, **m.timings_ms})

    def register_points(self, points_C: np.ndarray, q_TC: np.ndarray, r_CT_C: np.ndarray,
                        surface: FrontSurface) -> IcpResult:
        """ICP pose of the points from a predicted pose, front surface refreshed once.

        Parameters
        ----------
        points_C : (n, 3) ndarray
            Measured stereo points in {C} [m].
        q_TC : (4,) ndarray
            Predicted quaternion {C}->{T}, scalar-last.
        r_CT_C : (3,) ndarray
            Predicted chaser->target position in {C} [m].
        surface : FrontSurface
            Front surface at that pose (the first pass's model points).

        Returns
        -------
        IcpResult
            The last successful pass, iterations summed.
        """
        # two passes: the front surface of the predicted pose may show faces the target
        # does not show at its true pose; the second pass matches the surface visible at
        # the first pass's result (bench/bench_icp.py: worst case 0.74 m -> 0.2 m from 10 deg off)
        res, _ = register(points_C, self.front, self.rig, q_TC, r_CT_C, self.icp_config, self.n_model_points,
                          passes=2, first_front=surface)
        return res


@contextmanager
def _stopwatch(ms: dict[str, float], stage: str) -> Iterator[None]:
    """Record the wall time of the block in ``ms[stage]`` [ms]; nothing if it raises."""
    tic = time.perf_counter()
    yield
    ms[stage] = 1e3 * (time.perf_counter() - tic)
