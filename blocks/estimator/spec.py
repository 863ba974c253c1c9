"""Ports and parameters of the vision estimator block (Terui §2.2-2.5, Fig. 4)."""

from __future__ import annotations

from rpo.blocks.ports import BlockSpec, Param, Port

_Q0 = [0.0, 0.0, 0.0, 1.0]
_Z3 = [0.0, 0.0, 0.0]

SPEC = BlockSpec(
    name="estimator",
    doc="Vision estimator: stereo -> front surface -> ICP -> position and attitude EKFs (eqs. 4-5).",
    inputs=(
        Port("img_left", "1", 1, "left camera image, 8-bit grey, lossless text (rpo.blocks.imagecodec: raw or PNG)", default="", kind="string"),
        Port("img_right", "1", 1, "right camera image, 8-bit grey, lossless text (rpo.blocks.imagecodec: raw or PNG)", default="", kind="string"),
        Port("frame_count", "1", 1, "camera frame counter; a change means a new pair", default=0, kind="integer"),
        Port("t_capture", "s", 1, "time the current pair was captured"),
        Port("q_CI", "1", 4, "chaser attitude q_CI ({I} -> {C}) from its own sensors, scalar-last", default=_Q0),
        Port("omega_gyro_C", "rad/s", 3, "chaser gyro rate in {C} (accepted; q_CI is used directly)"),
        Port("F_C", "N", 3, "chaser thrust in {C}, the position filter's known input"),
        Port("q_HI", "1", 4, "Hill frame attitude q_HI ({I} -> {H}), scalar-last", default=_Q0),
    ),
    outputs=(
        Port("r_CT_C_est", "m", 3, "estimated chaser->target position in {C}", default=[0.0, -18.0, 0.0]),
        Port("v_TC_C_est", "m/s", 3, "estimated inertial derivative of r_C - r_T, in {C}"),
        Port("q_TC_est", "1", 4, "estimated relative attitude q_TC ({C} -> {T}), scalar-last, w >= 0",
             default=_Q0),
        Port("omega_IT_T_est", "rad/s", 3, "estimated target angular velocity relative to {I}, in {T}"),
        Port("est_valid", "1", 1, "tracking (track_state 2), filters initialised and covariance within the "
             "validity bounds", default=False, kind="boolean"),
        Port("track_state", "1", 1, "0 lost (acquisition found no unambiguous pose), 1 acquiring, 2 tracking",
             default=1, kind="integer"),
        Port("meas_reliable", "1", 1, "the latest released image measurement was reliable and fused, confirmed an "
             "earlier fix through the innovation gate, and the estimate after it is trusted within 5 deg "
             "(rpo.blocks.estimator.reliability.is_trusted)",
             default=False, kind="boolean"),
        Port("n_points", "1", 1, "measured stereo points given to ICP (latest image)", default=0, kind="integer"),
        Port("n_model_points", "1", 1, "front-surface model points (latest image)", default=0, kind="integer"),
        Port("icp_residual", "m", 1, "ICP RMS residual of the latest image (NaN-free: -1 if none)",
             default=-1.0),
        Port("icp_iterations", "1", 1, "ICP iterations of the latest image", default=0, kind="integer"),
        Port("images_processed", "1", 1, "image pairs whose measurement was released", default=0,
             kind="integer"),
        Port("P_diag", "mixed", 12,
             "covariance diagonal: r_CT_C (m^2, {C}) 3, v_TC_C (m^2/s^2, {C}) 3, attitude (rad^2, {T}) 3, "
             "omega_IT_T (rad^2/s^2, {T}) 3"),
    ),
    params=(
        # stereo rig: must match the camera block
        Param("width", "px", 1, 640, "image width (must match the camera)", kind="integer", lower=16),
        Param("height", "px", 1, 480, "image height (must match the camera)", kind="integer", lower=16),
        Param("hfov_deg", "deg", 1, 35.0, "horizontal field of view (must match the camera)", lower=1.0, upper=170.0),
        Param("baseline", "m", 1, 0.4, "stereo baseline along x_K (must match the camera)", positive=True),
        Param("calibration", "1", 1, "", "stereo calibration file (OpenCV YAML/JSON, docs/images.md): its "
              "rectified rig replaces width/height/hfov_deg/baseline; '' = use those", kind="string"),
        Param("target", "1", 1, "", "target mesh file in {T}, as the camera's; '' = default satellite",
              kind="string"),
        Param("target_scale", "1", 1, 1.0, "mesh file units to metres", positive=True),
        # models
        Param("I_T", "kg m2", 9, [1300.0, 0, 0, 0, 1700.0, 0, 0, 0, 2000.0],
              "target inertia in {T}, row-major 3x3 (Euler's equations, eq. 5)"),
        Param("m_C", "kg", 1, 3.59, "chaser mass (F_C / m_C drives eq. 4's model)", positive=True),
        Param("altitude_m", "m", 1, 500e3, "circular target orbit altitude: the CW mean motion", positive=True),
        # noise
        Param("sigma_r_K", "m", 3, [0.05, 0.05, 0.10],
              "ICP position noise std along x_K, y_K, z_K (z_K = depth)", positive=True),
        Param("sigma_att_meas", "rad", 1, 0.015, "ICP attitude noise std per axis", positive=True),
        Param("fit_covariance", "1", 1, True, "each fit's attitude noise from its point-to-plane Hessian, at least "
              "sigma_att_meas (False: sigma_att_meas, grown as range^2.5 beyond 20 m)", kind="boolean"),
        Param("sigma_q_CI", "rad", 1, 1e-4, "chaser attitude knowledge std per axis", lower=0.0),
        Param("q_acc", "m2/s3", 1, 1e-6, "white unmodelled acceleration PSD per axis (position filter)",
              positive=True),
        Param("q_alpha", "rad2/s3", 1, 1e-8, "white unmodelled angular acceleration PSD per axis (attitude filter)",
              positive=True),
        # initial guess (ICP pre-alignment before the first reliable image) and initial covariance
        Param("r_CT_C0", "m", 3, [0.0, -18.0, 0.0], "expected chaser->target position in {C} at the first image"),
        Param("q_TC0", "1", 4, _Q0, "expected q_TC at the first image, scalar-last"),
        Param("v_TC_H0", "m/s", 3, _Z3, "initial relative velocity guess in {H}"),
        Param("omega_IT_T0", "rad/s", 3, _Z3, "initial target rate guess in {T}"),
        Param("sigma_r0", "m", 1, 1.0, "std of the initial position guess (P_diag before initialisation)",
              positive=True),
        Param("sigma_att0", "rad", 1, 0.1, "std of the initial attitude guess (P_diag before initialisation)",
              positive=True),
        Param("sigma_v0", "m/s", 1, 0.05, "initial velocity std at initialisation", positive=True),
        Param("sigma_omega0", "rad/s", 1, 0.05, "initial rate std at initialisation", positive=True),
        # classification, gating, validity
        Param("min_points", "1", 1, 100, "fewest points ICP must use for a reliable image", kind="integer", lower=3),
        Param("max_icp_residual", "m", 1, 0.2, "largest ICP RMS residual of a reliable image", positive=True),
        Param("max_fit_sigma_att", "rad", 1, 0.14, "largest attitude std of a reliable fit's own covariance up to "
              "20 m, growing as range^2 beyond (a fit that leaves a rotation unobservable is refused)",
              positive=True),
        Param("gate_probability", "1", 1, 0.999, "chi-square NIS gate probability (3 dof, each filter)",
              lower=0.5, upper=0.999999),
        Param("max_rejections", "1", 1, 3, "consecutive gate rejections of good ICP fits that re-initialise",
              kind="integer", lower=1),
        Param("valid_sigma_r", "m", 1, 1.0, "est_valid only while every position std is below this", positive=True),
        Param("valid_sigma_att", "rad", 1, 0.2, "est_valid only while every attitude std is below this",
              positive=True),
        # acquisition and track loss (rpo.blocks.estimator.acquisition, .track)
        Param("acquisition", "1", 1, True, "global pose acquisition over SO(3) at the start and after a track "
              "loss (False: track from the prior r_CT_C0, q_TC0 only, the paper)", kind="boolean"),
        Param("acquisition_ambiguity_ratio", "1", 1, 1.5, "an acquired pose needs the second-best distinct pose "
              "to score this many times worse, else the view is ambiguous", lower=1.0),
        Param("track_loss_unreliable", "1", 1, 4, "consecutive unreliable images that lose the track",
              kind="integer", lower=1),
        Param("max_tumble_rate", "rad/s", 1, 0.3, "largest target rate |omega_IT_T| expected (0.3: 10 deg/s about "
              "each axis): bounds how far the target can have turned since an acquisition when the next "
              "image checks the rate", positive=True),
        Param("track_blackout_s", "s", 1, 20.0, "a gap between images longer than this loses the track",
              positive=True),
        Param("latency_s", "s", 1, 0.0, "an image's estimate is fused latency_s after t_capture", lower=0.0),
        # stereo, front surface, ICP
        Param("stereo_window", "px", 1, 17, "SAD window side (eq. 1; the paper's 17)", kind="integer", lower=5,
              upper=51),
        Param("stereo_window_far", "px", 1, 13, "SAD window when the predicted nearest depth is beyond 20 m (with "
              "stereo_num_disparities 0; docs/blocks/vision.md); 0: stereo_window at every range", kind="integer",
              lower=0, upper=51),
        Param("direct_range", "m", 1, 21.0, "beyond this range of the ICP fit its pose is refined by direct "
              "alignment of the pair through the model (blocks/estimator/direct.py); 0: never", lower=0.0),
        Param("stereo_num_disparities", "px", 1, 0, "disparity search range, multiple of 16; 0: sized per image "
              "from the predicted range (5-50 m)", kind="integer", lower=0),
        Param("stereo_thin_fraction", "1", 1, 1.0 / 30.0, "fraction of stereo points kept (paper 1/30)",
              positive=True, upper=1.0),
        Param("stereo_max_points", "1", 1, 2000, "stereo point budget after thinning", kind="integer", lower=0),
        Param("use_roi", "1", 1, True, "match only the predicted target region of the image", kind="boolean"),
        Param("n_model_samples", "1", 1, 30000, "model surface samples drawn once", kind="integer", lower=100),
        Param("n_front_points", "1", 1, 1000, "front-surface model points wanted per image", kind="integer", lower=10),
        Param("icp_variant", "1", 1, "point_to_plane", "'point_to_plane' or 'point_to_point' (Horn)",
              kind="string"),
        Param("icp_max_iterations", "1", 1, 40, "T_m, ICP iteration limit (Fig. 6)", kind="integer", lower=1),
        Param("icp_tolerance", "m", 1, 1e-4, "T_E, ICP stop on the change of mean distance", lower=0.0),
        Param("icp_max_rotation_deg", "deg", 1, 30.0, "ICP divergence guard: rotation from the prediction",
              positive=True),
        Param("icp_max_translation", "m", 1, 3.0, "ICP divergence guard: shift from the prediction", positive=True),
        Param("icp_robust_k", "1", 1, 2.385, "Cauchy weights on the point-to-plane residuals, in robust scales (the "
              "stereo depth errors' heavy tail); 0: plain least squares, the paper", lower=0.0),
        Param("seed", "1", 1, 0, "seed of the point thinning and sampling", kind="integer"),
    ),
)
