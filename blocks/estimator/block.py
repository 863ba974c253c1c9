"""The vision estimator block (Terui Fig. 4): images in, relative motion out.

Each step (the control rate, ~0.1-1 s):

1. inputs are checked without raising: a non-finite or zero quaternion or
   thrust is replaced by the last good value and the step is flagged, so an
   image arriving with it is classified unreliable;
2. a new image pair (``frame_count`` changed) captured at ``t_capture`` is
   measured at once: the filters' prediction at ``t_capture`` gives the
   front-surface model, the region to match and ICP's pre-alignment
   (:mod:`rpo.blocks.estimator.measurement`);
3. the measurement is released ``latency_s`` after ``t_capture``: released
   measurements whose release time is at most ``t + dt`` are gated and fused
   at ``t_capture`` (:mod:`rpo.blocks.estimator.fusion`), and only then do the
   outputs at ``t + dt`` see them (with ``latency_s = 0`` the image taken at
   ``t`` is in the outputs at ``t + dt``);
4. both filters predict over ``[t, t + dt]`` with the held inputs.

Bad data never raises: an empty, black, wrong-size or corrupt pair, an ICP
failure or a gate rejection sets ``meas_reliable`` False and the filters
coast. ``est_valid`` is False until the first reliable image, whenever a
position or attitude standard deviation exceeds its validity bound and while
the track is not ``tracking`` (output ``track_state``: global acquisition at
the start and after a track loss, :mod:`rpo.blocks.estimator.track`).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.errors import ParameterError, PortError
from rpo.blocks.estimator.acquisition import AcquisitionConfig
from rpo.blocks.estimator.fusion import Fusion, FusionConfig
from rpo.blocks.estimator.icp import IcpConfig
from rpo.blocks.estimator.measurement import ImageMeasurement, MeasurementPipeline
from rpo.blocks.estimator.reliability import ReliabilityConfig
from rpo.blocks.estimator.spec import SPEC
from rpo.blocks.estimator.stereo import StereoConfig
from rpo.blocks.estimator.track import TRACKING, TrackConfig, TrackMonitor
from rpo.blocks.frames import angle_between, canonical
from rpo.blocks.ports import Block, coerce
from rpo.blocks.scene.calibration import read_calibration
from rpo.blocks.scene.rig import StereoRig
from rpo.blocks.scene.target import target_from_spec


#: [deg] added to the rate check's reach: the error of the fix the prediction carries forward
REACH_MARGIN_DEG = 15.0
#: [deg] a tracking fit and an acquisition of the same image closer than this are the same pose
RATE_CHECK_AGREE_DEG = 10.0


def _configs(p: Mapping[str, Any]) -> tuple[StereoRig, StereoConfig, IcpConfig, ReliabilityConfig]:
    # a calibration file (a replay folder's) gives the rig its pairs were rectified onto
    rig = read_calibration(p["calibration"]).rectified_rig() if p["calibration"] else \
        StereoRig(p["width"], p["height"], p["hfov_deg"], p["baseline"])
    stereo = StereoConfig(window=p["stereo_window"], num_disparities=p["stereo_num_disparities"] or 48,
                          thin_fraction=p["stereo_thin_fraction"], max_points=p["stereo_max_points"], seed=p["seed"])
    far = p["stereo_window_far"]
    if far and (far % 2 != 1 or not 5 <= far <= 51):
        raise ParameterError(f"estimator: stereo_window_far={far} (0, or odd in 5..51)")
    icp = IcpConfig(max_iterations=p["icp_max_iterations"], tolerance=p["icp_tolerance"], variant=p["icp_variant"],
                    max_rotation_deg=p["icp_max_rotation_deg"], max_translation=p["icp_max_translation"],
                    robust_k=p["icp_robust_k"])
    rel = ReliabilityConfig(min_points=p["min_points"], max_residual=p["max_icp_residual"],
                            gate_probability=p["gate_probability"],
                            max_fit_sigma_deg=math.degrees(p["max_fit_sigma_att"]))
    return rig, stereo, icp, rel


class VisionEstimatorBlock(Block):
    """Stereo + front surface + ICP + EKFs, as one block (module docstring).

    Parameters
    ----------
    params : mapping, optional
        Values for :data:`rpo.blocks.estimator.spec.SPEC` parameters; bad values
        raise :class:`~rpo.blocks.errors.ParameterError` listing every problem, a
        missing mesh file :class:`rpo.blocks.scene.target.MeshFileError`.
    """

    accepts_bad_inputs = True  # NaN or unreadable inputs: flagged and coasted, never an FMI error

    spec = SPEC

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        super().__init__(params)
        p = self.params
        try:
            self.rig, stereo, icp, rel = _configs(p)
        except (ValueError, ParameterError) as exc:
            raise ParameterError(f"block estimator: {exc}") from None
        I_T = np.asarray(p["I_T"], float).reshape(3, 3)
        if not (np.allclose(I_T, I_T.T) and np.all(np.linalg.eigvalsh(I_T) > 0)):
            raise ParameterError(f"block estimator: I_T must be symmetric positive definite, got {I_T.tolist()}")
        self.model = target_from_spec(p["target"], p["target_scale"])
        self.pipeline = MeasurementPipeline(
            self.model, self.rig, stereo, icp, rel, p["n_model_samples"], p["n_front_points"], p["use_roi"],
            p["seed"], auto_disparities=p["stereo_num_disparities"] == 0,
            acquisition=AcquisitionConfig(ambiguity_ratio=p["acquisition_ambiguity_ratio"]),
            far_window=p["stereo_window_far"], direct_range=p["direct_range"])
        self.track_config = TrackConfig(p["acquisition"], p["track_loss_unreliable"], p["track_blackout_s"])
        D_CK = self.rig.D_KC.T
        self.fusion_config = FusionConfig(
            n=mean_motion(R_E + p["altitude_m"]), m_C=p["m_C"], I_T=I_T, q_acc=p["q_acc"], q_alpha=p["q_alpha"],
            R_r_C=D_CK @ np.diag(p["sigma_r_K"] ** 2) @ D_CK.T,
            R_att=(p["sigma_att_meas"] ** 2 + p["sigma_q_CI"] ** 2) * np.eye(3),
            v_TC_H0=p["v_TC_H0"], omega_IT_T0=p["omega_IT_T0"], sigma_v0=p["sigma_v0"],
            sigma_omega0=p["sigma_omega0"], reliability=rel, max_rejections=p["max_rejections"],
            history_s=p["latency_s"] + 30.0, sigma_r_K=np.asarray(p["sigma_r_K"], float), D_KC=self.rig.D_KC,
            use_fit_covariance=bool(p["fit_covariance"]))
        self.q_TC0 = canonical(p["q_TC0"])

    # -- block contract -----------------------------------------------------
    def initialize(self, t0: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Reset the filters (uninitialised) and look at the pair present at ``t0``."""
        self.fusion = Fusion(self.fusion_config)
        self.fusion.start(t0)
        self.track = TrackMonitor(self.track_config)
        self.last_frame_count = 0  # the camera's frame_count of the last pair measured (0: none yet)
        self.pending: list[ImageMeasurement] = []
        self.last_measurement: ImageMeasurement | None = None
        self.reliable = False
        self.last_reason = ""
        self.images = 0
        self.good = {"q_CI": np.array([0.0, 0.0, 0.0, 1.0]), "q_HI": np.array([0.0, 0.0, 0.0, 1.0]),
                     "F_C": np.zeros(3)}
        self._cycle(float(t0), 0.0, u)
        return self._outputs()

    def step(self, t: float, dt: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Advance from ``t`` to ``t + dt`` [s] with the inputs ``u`` held."""
        self._cycle(float(t), float(dt), u)
        self.fusion.advance(float(t), float(dt))
        self.track.on_time(float(t) + float(dt))
        return self._outputs()

    @classmethod
    def coerce_inputs(cls, raw: Mapping[str, Any]) -> dict[str, Any]:
        """Inputs in block form without the finiteness check (flags, not errors)."""
        out = {}
        for port in cls.spec.inputs:
            try:
                out[port.name] = coerce(port, raw[port.name], check_finite=False) if port.name in raw \
                    else port.default_value()
            except PortError:
                out[port.name] = None  # unreadable: treated as missing data below
        return out

    # -- one cycle ------------------------------------------------------------
    def _cycle(self, t: float, dt: float, u: Mapping[str, Any]) -> None:
        u = self.coerce_inputs(u)
        inputs_ok = self._hold_inputs(u)
        frame_count = u["frame_count"]
        if frame_count is not None and frame_count != self.last_frame_count:
            self.last_frame_count = frame_count
            self.pending.append(self._measure(t, u, inputs_ok))
        release = t + dt + 1e-9
        while self.pending and self.pending[0].t_capture + self.params["latency_s"] <= release:
            m = self.pending.pop(0)
            verdict = self.fusion.fuse(m)
            self.track.on_fused(m.kind, verdict.reliable, verdict.reason, verdict.initialised)
            self.last_measurement, self.reliable, self.images = m, verdict.labelled, self.images + 1
            self.last_reason = verdict.reason

    def _hold_inputs(self, u: dict[str, Any]) -> bool:
        ok = True
        for name in ("q_CI", "q_HI", "F_C"):
            v = u[name]
            good = v is not None and np.all(np.isfinite(v)) and (name == "F_C" or np.linalg.norm(v) > 0.5)
            if good:
                self.good[name] = canonical(v) if name != "F_C" else np.asarray(v, float)
            ok &= bool(good)
        self.fusion.set_inputs(self.good["q_CI"], self.good["q_HI"], self.good["F_C"])
        return ok

    def _measure(self, t: float, u: dict[str, Any], inputs_ok: bool) -> ImageMeasurement:
        t_cap = u["t_capture"]
        if t_cap is None or not np.isfinite(t_cap) or t_cap > t + 1e-9:
            t_cap = t  # an unusable capture time: the pair is taken as captured now
            inputs_ok = False
        r_pred, q_pred = self.fusion.predicted_pose(t_cap, self.params["r_CT_C0"], self.q_TC0)
        how = self.track.on_image(t_cap)
        if not inputs_ok:
            return ImageMeasurement(t_cap, False, "non-finite or invalid input at the image", r_pred, q_pred,
                                    kind="acquire" if how == "acquire" else "track")
        if how == "acquire":
            return self.pipeline.acquire(t_cap, u["img_left"], u["img_right"], q_pred, r_pred)
        if how == "rate":
            return self._rate_check(t_cap, u, q_pred, r_pred)
        return self.pipeline.measure(t_cap, u["img_left"], u["img_right"], q_pred, r_pred)

    def _rate_check(self, t_cap: float, u: dict[str, Any], q_pred: np.ndarray, r_pred: np.ndarray) -> ImageMeasurement:
        """The image after an acquisition: tracked, and acquired again when the prediction may be far off.

        The prediction carries the acquired attitude forward at the rate guess, so at a fast tumble
        it can be tens of degrees off, and a tracking fit from it can stop in a wrong minimum that
        the filters' wide rate uncertainty still lets through the gate. So unless the target cannot
        have turned beyond the tracking fit's own guard (``icp_max_rotation_deg``) since the fix,
        the image is acquired again, within the poses the target can have reached
        (``max_tumble_rate``): a symmetry twin turned 180 deg away cannot answer. The tracking fit
        stands when it passes the gates and the acquisition finds nothing unambiguous that differs
        from it by more than ``RATE_CHECK_AGREE_DEG``; otherwise the acquired fix sets the rate from
        the two fixes (:meth:`rpo.blocks.estimator.fusion.Fusion.fuse`).
        """
        m = self.pipeline.measure(t_cap, u["img_left"], u["img_right"], q_pred, r_pred)
        passes = self.fusion.would_pass(m)
        turn = self.fusion.turn_since_fix(t_cap, self.params["max_tumble_rate"])
        reach = None if turn is None else math.degrees(turn) + REACH_MARGIN_DEG
        if passes and reach is not None and reach <= self.params["icp_max_rotation_deg"]:
            return m  # the truth is within the tracking fit's own reach of the prediction
        fix = self.pipeline.acquire(t_cap, u["img_left"], u["img_right"], q_pred, r_pred, kind="rate",
                                    within_deg=reach)
        if passes and (not fix.ok or math.degrees(angle_between(fix.q_TC, m.q_TC)) <= RATE_CHECK_AGREE_DEG):
            return m  # tracked, and nothing unambiguous says otherwise: fused (and gated) as tracking
        return fix if fix.ok else m  # fuse() gates a tracking fit that failed the prediction

    def _outputs(self) -> dict[str, Any]:
        p = self.params
        if self.fusion.initialized:
            out = self.fusion.outputs()
            sd = np.sqrt(np.maximum(out["P_diag"], 0.0))
            valid = bool(np.all(sd[:3] <= p["valid_sigma_r"]) and np.all(sd[6:9] <= p["valid_sigma_att"])
                         and self.track.state == TRACKING)
            out["q_TC_est"] = canonical(out["q_TC_est"])
        else:
            out = {"r_CT_C_est": np.array(p["r_CT_C0"], float), "v_TC_C_est": np.zeros(3),
                   "q_TC_est": self.q_TC0.copy(), "omega_IT_T_est": np.array(p["omega_IT_T0"], float),
                   "P_diag": np.concatenate([np.full(3, p["sigma_r0"] ** 2), np.full(3, p["sigma_v0"] ** 2),
                                             np.full(3, p["sigma_att0"] ** 2), np.full(3, p["sigma_omega0"] ** 2)])}
            valid = False
        m = self.last_measurement
        finite = m is not None and np.isfinite(m.residual)
        out.update(est_valid=valid, meas_reliable=bool(self.reliable),
                   n_points=int(m.n_points) if m else 0, n_model_points=int(m.n_model_points) if m else 0,
                   icp_residual=float(m.residual) if finite else -1.0,
                   icp_iterations=int(m.iterations) if m else 0, images_processed=int(self.images),
                   track_state=int(self.track.state))
        return out

    @property
    def last_classification(self) -> str:
        """Reason of the latest released measurement's classification (``""`` before any)."""
        return getattr(self, "last_reason", "")
