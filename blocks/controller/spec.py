"""Declaration of the sliding-mode controller block (Terui §3.1-3.2).

Every default below is one of the scenario's numbers; each carries its reason.
The gains are the worked example of ``rpo.blocks.controller.design``
(:func:`~rpo.blocks.controller.design.design_position_gains` /
:func:`~rpo.blocks.controller.design.design_attitude_gains`), rounded; a test checks
that the defaults and the design agree.
"""

from __future__ import annotations

import numpy as np

from rpo.blocks.ports import BlockSpec, Param, Port

#: Maximum number of guidance waypoints the parameter arrays hold.
N_WAYPOINTS = 8

# Default manoeuvre (paper Table 1 / Fig. 10, Fig. 14 notes): station keeping at
# [0,18,0] m until 200 s, up to [0,18,10] m by 500 s (at 450 s it is on the way
# up), hold there to 700 s (the paper shows 700 s at [0,18,10]), back by 900 s
# (at 750 s it is on the way back), hold to 1000 s (the paper's 1000 s image is
# at the initial position).
_A = [0.0, 18.0, 0.0]
_B = [0.0, 18.0, 10.0]
_WP_T = [0.0, 200.0, 500.0, 700.0, 900.0, 1000.0]
_WP_R = [_A, _A, _B, _B, _A, _A]
DEFAULT_WP_T = _WP_T + [_WP_T[-1] + 1.0 * (i + 1) for i in range(N_WAYPOINTS - len(_WP_T))]
DEFAULT_WP_R_T = list(np.ravel(_WP_R + [_A] * (N_WAYPOINTS - len(_WP_R))))

#: Position law variants (parameter ``pos_law``).
POS_LAW_PAPER, POS_LAW_VEL_FF, POS_LAW_ACC_FF, POS_LAW_SYNC_FF = 0, 1, 2, 3
#: What an infeasible synchronised hold does (parameter ``sync_limit``).
SYNC_REFUSE, SYNC_CLOSEST = 0, 1
#: Attitude law variants (parameter ``att_law``).
ATT_LAW_PAPER, ATT_LAW_LOS_RATE = 0, 1

SPEC = BlockSpec(
    name="controller",
    doc="Sliding-mode position and attitude control with waypoint guidance (Terui eqs. 6-16).",
    inputs=(
        Port("r_CT_C", "m", 3, "chaser->target position in {C} (estimate or truth)", default=[0.0, -18.0, 0.0]),
        Port("v_TC_C", "m/s", 3, "inertial derivative of r_C - r_T, in {C} (estimate or truth)"),
        Port("q_TC", "1", 4, "attitude of {T} w.r.t. {C} (D_TC), scalar-last", default=[0.0, 0.0, 0.0, 1.0]),
        Port("omega_IT_T", "rad/s", 3, "target angular velocity w.r.t. {I}, in {T} (estimate or truth)"),
        Port("est_valid", "1", 1, "the estimate inputs may be used", default=True, kind="boolean"),
        Port("omega_IC_C", "rad/s", 3, "chaser angular velocity w.r.t. {I}, in {C} (gyro)"),
    ),
    outputs=(
        Port("F_C", "N", 3, "realised thrust in {C} after thruster allocation (eq. 6), held over the step"),
        Port("T_C", "N m", 3, "commanded control torque in {C} (eq. 10), held over the step"),
        Port("theta_LOS", "rad", 1, "angle between the boresight and the target direction (eq. 15)"),
        Port("S_p", "m/s", 3, "position sliding surface in {C} (eq. 7)"),
        Port("S_a", "rad/s", 3, "attitude sliding surface in {C} (eq. 11)"),
        Port("r_e_C", "m", 3, "position error w.r.t. the reference point, in {C} (eq. 8)"),
        Port("r_req_T", "m", 3, "guidance reference position of the chaser in {T}"),
        Port("v_req_T", "m/s", 3, "time derivative in {T} of r_req_T (guidance feedforward)"),
        Port("F_thr", "N", 6, "thruster forces (+X,-X,+Y,-Y,+Z,-Z), mean over the step"),
        Port("safe_mode", "1", 1, "true when the estimate was invalid or not finite: coast, gyro rate damping",
             default=False, kind="boolean"),
        Port("sync_fraction", "1", 1, "synchronisation fraction s: 0 reference held in {R}, 1 fixed in {T}"),
        Port("a_sync_req", "m/s2", 1, "acceleration of holding the current waypoint fixed in {T} (estimated rate)"),
        Port("sync_feasible", "1", 1, "a_sync_req within the feed-forward share of the thrust",
             default=True, kind="boolean"),
    ),
    params=(
        # The paper's chaser (Table 2): a 3.59 kg micro satellite.
        Param("m_C", "kg", 1, 3.59, "chaser mass m, eq. 6", positive=True),
        # ~0.25 m cube of 3.59 kg: m a^2/6 = 0.037 kg m^2; slightly unequal axes.
        Param("I_C", "kg m2", 3, [0.040, 0.035, 0.045], "chaser principal moments of inertia I, eq. 10",
              positive=True),
        # Position gains: double pole at -0.1 1/s in the linear region (2 % settling
        # ~58 s); alpha_p m = 43 mN stays under the 50 mN thruster, leaving 14 %
        # for the feedforward; see docs/control-design.md.
        Param("k_p", "1/s", 1, 0.05, "position sliding-surface slope k_p, eq. 7", positive=True),
        Param("alpha_p", "m/s2", 1, 0.012, "position reaching gain alpha_p, eq. 6", positive=True),
        Param("eps_p", "m/s", 1, 0.06, "position boundary layer eps_p, eq. 6", positive=True),
        # Attitude gains: double pole at -0.3 1/s (settling ~19 s); alpha_a max(I)
        # = 4.2 mN m is 85 % of the 5 mN m wheel torque.
        Param("k_a1", "rad/s", 1, 0.3, "LOS-error slope k_a1, eq. 11", positive=True),
        Param("k_a2", "rad/s", 1, 0.3, "roll (about LOS) slope k_a2, eq. 11", positive=True),
        Param("alpha_a", "rad/s2", 1, 0.094, "attitude reaching gain alpha_a, eq. 10", positive=True),
        Param("eps_a", "rad/s", 1, 0.1567, "attitude boundary layer eps_a, eq. 10", positive=True),
        # Six one-sided cold-gas thrusters of the micro-satellite class (10-100 mN);
        # the same 50 mN per axis as the dynamics block's thrust_max.
        Param("thr_F_max", "N", 1, 0.05, "maximum force of each of the six thrusters", positive=True),
        # 0: ideal proportional throttling. A real valve: ~5e-5 N s (1 ms at 50 mN).
        Param("thr_min_impulse", "N s", 1, 0.0, "minimum impulse bit per thruster per step (0: none)", lower=0.0),
        Param("thr_on_quantum", "s", 1, 0.0, "PWM on-time resolution within a step (0: continuous)", lower=0.0),
        # Reaction-wheel torque of a micro satellite (same limit the plant applies).
        Param("T_max", "N m", 3, [5e-3, 5e-3, 5e-3], "per-axis limit of the commanded torque", positive=True),
        Param("dt_ctrl", "s", 1, 0.1, "hold interval assumed for the pulses of the initial command", positive=True),
        Param("wp_n", "1", 1, 6, "number of waypoints used (1..8)", kind="integer", lower=1, upper=N_WAYPOINTS),
        Param("wp_t", "s", N_WAYPOINTS, DEFAULT_WP_T, "waypoint times, strictly increasing (first wp_n used)"),
        Param("wp_r_T", "m", 3 * N_WAYPOINTS, DEFAULT_WP_R_T,
              "waypoint positions r_req_T in {T}, x,y,z per waypoint (first wp_n used)"),
        Param("pos_law", "1", 1, POS_LAW_ACC_FF,
              "0: paper eqs. 6-9; 1: + guidance velocity in v_e; 2: 1 + reference-acceleration feedforward; "
              "3: 2 + the Euler term w_dot x r (Euler's equations with I_T)",
              kind="integer", lower=0, upper=3),
        # Synchronised flight about a rotating target (issue 14, docs/control-design.md). Off by
        # default: waypoints are then always fixed in {T}, the paper's behaviour.
        Param("sync_on", "1", 1, False, "blend the reference between {R} (frozen) and {T} with sync_t",
              kind="boolean"),
        Param("sync_t", "s", 4, [0.0, 1.0, 1e9, 1e9 + 1.0],
              "blend into synchronisation from/to, out of it from/to (used with sync_on)"),
        Param("I_T", "kg m2", 9, [1300.0, 0, 0, 0, 1700.0, 0, 0, 0, 2000.0],
              "target inertia in {T} for the Euler term and the feasibility check, row-major 3x3"),
        Param("omega_IT_T_design", "rad/s", 3, [0.0, 0.0, 0.0],
              "target rate the hold is checked for before the run (0: no check)"),
        # Half the thrust for the feed-forward of the rotating reference: the reaching law's
        # alpha_p m = 43 mN is only used far from the surface; near it the feedback needs little.
        Param("ff_fraction", "1", 1, 0.5, "share of thr_F_max/m_C and T_max available to the synchronised hold",
              lower=0.0, upper=1.0),
        Param("sync_limit", "1", 1, SYNC_REFUSE,
              "infeasible hold before the run: 0 refuse (one-line error); 1 fly the largest feasible fraction",
              kind="integer", lower=0, upper=1),
        Param("los_point_T", "m", 3, [0.0, 0.0, 0.0],
              "point in {T} the boresight keeps on (0: the target's centre of mass; a docking axis point)"),
        Param("att_law", "1", 1, ATT_LAW_LOS_RATE,
              "0: paper eq. 16; 1: + line-of-sight rate in the rate reference", kind="integer", lower=0, upper=1),
    ),
)
