"""Ports and parameters of the orbital and attitude dynamics block (paper §3, Fig. 9)."""

from __future__ import annotations

from rpo.blocks.ports import BlockSpec, Param, Port

_Q0 = [0.0, 0.0, 0.0, 1.0]
_Z3 = [0.0, 0.0, 0.0]

SPEC = BlockSpec(
    name="dynamics",
    doc="Target and chaser orbit (two-body + J2) and attitude about the Earth, wheels, thrusters, gyro, sun.",
    inputs=(
        Port("F_C", "N", 3, "commanded thrust on the chaser in {C} (saturated per axis at thrust_max)"),
        Port("T_C", "N m", 3, "commanded wheel torque on the chaser body in {C} (torque and momentum limited)"),
    ),
    outputs=(
        Port("r_TC_H", "m", 3, "target->chaser position in {H} (paper r^H_TC)"),
        Port("v_TC_H", "m/s", 3, "Hill-frame time derivative of r_TC_H, in {H}"),
        Port("r_CT_C", "m", 3, "chaser->target position in {C} (paper r^C_CT)"),
        Port("v_TC_C", "m/s", 3, "inertial time derivative of r_C - r_T, in {C} (eq. 9)"),
        Port("q_TI", "1", 4, "target attitude q_TI ({I} -> {T}), scalar-last, w >= 0", default=_Q0),
        Port("omega_IT_T", "rad/s", 3, "target angular velocity relative to {I}, in {T}"),
        Port("q_CI", "1", 4, "chaser attitude q_CI ({I} -> {C}), scalar-last, w >= 0", default=_Q0),
        Port("omega_IC_C", "rad/s", 3, "true chaser angular velocity relative to {I}, in {C}"),
        Port("q_TC", "1", 4, "relative attitude q_TC ({C} -> {T}, D_TC), scalar-last, w >= 0", default=_Q0),
        Port("q_HI", "1", 4, "Hill frame attitude q_HI ({I} -> {H}), scalar-last, w >= 0", default=_Q0),
        Port("sun_C", "1", 3, "unit vector from the chaser toward the Sun, in {C}"),
        Port("sun_T", "1", 3, "unit vector from the target toward the Sun, in {T}"),
        Port("omega_gyro_C", "rad/s", 3, "gyro-measured chaser rate in {C}: true + bias + white noise"),
        Port("h_wheels_C", "N m s", 3, "reaction-wheel angular momenta along the {C} axes"),
        Port("F_applied_C", "N", 3, "thrust applied over the last step, in {C} (after saturation and thrust_scale)"),
        Port("T_applied_C", "N m", 3, "wheel torque on the body over the last step (mean), in {C}"),
    ),
    params=(
        # target orbit at t0 (classical elements; a = R_E + altitude_m)
        Param("altitude_m", "m", 1, 500e3, "target semi-major axis minus R_E (the altitude if circular)", positive=True),
        Param("ecc", "1", 1, 0.0, "target orbit eccentricity", lower=0.0, upper=0.9),
        Param("inclination_rad", "rad", 1, 0.9005898940290741, "target orbit inclination (51.6 deg)"),
        Param("raan_rad", "rad", 1, 0.0, "right ascension of the ascending node"),
        Param("argp_rad", "rad", 1, 0.0, "argument of perigee (unused when ecc = 0)"),
        Param("arg_lat_rad", "rad", 1, 0.0, "argument of latitude at t0 (argp + true anomaly)"),
        Param("j2_on", "1", 1, False, "add Earth's J2 to the gravity of both spacecraft", kind="boolean"),
        # chaser relative state at t0
        Param("r_TC_H0", "m", 3, [0.0, 18.0, 0.0], "target->chaser position in {H} at t0"),
        Param("v_TC_H0", "m/s", 3, _Z3, "Hill-frame derivative of r_TC_H at t0, in {H}"),
        # target attitude
        Param("q_TH0", "1", 4, _Q0, "target attitude relative to {H} at t0 (q_TH, scalar-last)"),
        Param("omega_IT_T0", "rad/s", 3, _Z3, "target angular velocity relative to {I} at t0, in {T}"),
        Param("I_T", "kg m2", 9, [1300.0, 0, 0, 0, 1700.0, 0, 0, 0, 2000.0],
              "target inertia about its c.o.m. in {T}, row-major 3x3"),
        # chaser attitude, mass, actuators
        Param("q_CT0", "1", 4, _Q0, "chaser attitude relative to {T} at t0 (q_CT, scalar-last)"),
        Param("omega_IC_C0", "rad/s", 3, _Z3, "chaser angular velocity relative to {I} at t0, in {C}"),
        Param("m_C", "kg", 1, 3.59, "chaser mass (paper Table 2), constant", positive=True),
        Param("I_C", "kg m2", 9, [0.040, 0, 0, 0, 0.035, 0, 0, 0, 0.045],
              "chaser inertia about its c.o.m. in {C}, wheels included, row-major 3x3"),
        Param("thrust_max", "N", 3, [0.05, 0.05, 0.05], "thrust limit per {C} axis", lower=0.0),
        Param("thrust_scale", "1", 3, [1.0, 1.0, 1.0],
              "thrust scale factor per {C} axis: applied = scale x saturated command (1: nominal)", lower=0.0),
        Param("wheel_torque_max", "N m", 3, [5e-3, 5e-3, 5e-3], "wheel torque limit per {C} axis", lower=0.0),
        Param("wheel_h_max", "N m s", 3, [0.05, 0.05, 0.05], "wheel momentum limit per {C} axis", lower=0.0),
        Param("h_wheels_C0", "N m s", 3, _Z3, "wheel momenta at t0, in {C}"),
        # environment and sensors
        Param("sun_H0", "1", 3, [0.0, 1.0, 0.0], "direction toward the Sun in {H} at t0 (normalised; fixed in {I})"),
        Param("gyro_bias_C", "rad/s", 3, [2e-6, -1e-6, 1.5e-6], "constant gyro bias in {C}"),
        Param("gyro_sigma", "rad/s", 1, 1e-5, "gyro white noise, standard deviation per sample and axis", lower=0.0),
        Param("gyro_seed", "1", 1, 1, "seed of the gyro noise generator", kind="integer"),
        Param("max_step_s", "s", 1, 0.1, "largest RK4 sub-step; a longer block step is split evenly", positive=True),
    ),
)
