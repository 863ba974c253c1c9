"""Scenario C: following a nutating target (issue 14), written as ``.ssd`` files.

``python -m rpo.systems.nutating`` rewrites ``systems/nutating_follow.ssd``
(vision in the loop) and ``systems/nutating_follow_truth.ssd`` (the same
manoeuvre on true states, the Δv and tracking baseline) from these functions;
a test checks the committed files against them, as for
:mod:`rpo.systems.library`, whose plant, camera and wiring they reuse.

The manoeuvre: the chaser starts 18 m along the target's angular momentum
(15° off its symmetry axis), moves over to the hold point on the symmetry
axis at 18 m while still inertially held, synchronises (the hold point then
stays fixed in {T} and sweeps the space cone in {H}), and moves in to 8 m.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rpo.blocks import frames
from rpo.blocks.dynamics.target_motion import Nutation
from rpo.systems.library import N_ORBIT, SYSTEMS, THRUST_MAX, THRUST_NOTE, truth_feedback, vision_closed_loop
from rpo.systems.library import write_all as write_systems
from rpo.systems.structure import SystemStructure

DEG = math.pi / 180.0
#: The target: oblate (major-axis spin, stable), symmetry axis Y_T, 1 deg/s spin, 15 deg nutation.
NUTATION = Nutation(spin_rate=1.0 * DEG, nutation_angle=15.0 * DEG, I_t=1500.0, inertia_ratio=1.2, axis=1)
H_H = np.array([0.0, 1.0, 0.0])  # angular momentum along +Y_H (along-track) at t0
U_H = np.array([0.0, 0.0, 1.0])  # symmetry axis tilted from it toward -Z_H
Q_TH0, OMEGA0 = NUTATION.initial_state(H_H, U_H)
R_START_H = [0.0, 18.0, 0.0]
R_START_T = (frames.dcm(np.array(Q_TH0)) @ np.array(R_START_H)).round(6).tolist()  # the start in {T} at t0
HOLD_FAR, HOLD_NEAR = [0.0, 18.0, 0.0], [0.0, 8.0, 0.0]
STOP = 900.0
# the time table: hold while the filters converge, cross over to the axis (held in {R}),
# synchronise, hold, move in, hold
WP_T = [0.0, 60.0, 200.0, 400.0, 600.0, 900.0, 901.0, 902.0]
WP_R = [R_START_T, R_START_T, HOLD_FAR, HOLD_FAR, HOLD_NEAR, HOLD_NEAR, HOLD_NEAR, HOLD_NEAR]
SYNC_T = [200.0, 300.0, 1e9, 1e9 + 1.0]
I_T_NOTE = (f"axisymmetric target [kg m2], I_t = {NUTATION.I_t:g} about X_T, Z_T and I_a = "
            f"{NUTATION.I_a:g} about the symmetry axis Y_T: inertia ratio I_a/I_t = {NUTATION.inertia_ratio:g} "
            "(a ~1500 kg bus, oblate so the spin is stable with energy dissipation)")

NUT_DYNAMICS = {
    "r_TC_H0": (R_START_H, "start 18 m along-track, on the angular momentum H (+Y_H): 15 deg, 4.7 m, "
                           "from the hold point on the symmetry axis"),
    "v_TC_H0": ([18.0 * N_ORBIT, 0.0, 0.0], "at rest in {I}: in the rotating {H} -n x r = [18 n, 0, 0] m/s"),
    "q_TH0": (Q_TH0, "symmetry axis Y_T tilted 15 deg (the nutation half-angle) from H = +Y_H toward -Z_H"),
    "omega_IT_T0": (OMEGA0, f"spin 1.0 deg/s about Y_T plus the transverse {NUTATION.transverse_rate / DEG:.3f} "
                            "deg/s about Z_T that 15 deg of nutation takes (omega_t = I_a w3 tan(theta)/I_t); "
                            f"body cone {NUTATION.body_cone_rate / DEG:.2f} deg/s, space cone "
                            f"{NUTATION.space_cone_rate / DEG:.3f} deg/s (period "
                            f"{360.0 / (NUTATION.space_cone_rate / DEG):.0f} s)"),
    "I_T": (NUTATION.inertia(), I_T_NOTE),
    "q_CT0": (frames.inverse(np.array(Q_TH0)).tolist(), "chaser axes along {H}: the boresight -Y_C looks at "
                                                        "the target from +Y_H (theta_LOS = 0 at t0)"),
    "m_C": (3.59, "chaser mass, paper Table 2"),
    "thrust_max": ([THRUST_MAX] * 3, THRUST_NOTE),
    "sun_H0": ([0.0, 1.0, 0.0], "Sun toward +Y_H: behind the camera, as in the proximity scenario"),
}
NUT_CONTROLLER = {
    "m_C": (3.59, "chaser mass, paper Table 2 (eq. 6)"),
    "thr_F_max": (THRUST_MAX, THRUST_NOTE),
    "pos_law": (3, "reference-acceleration feed-forward with the Euler term w_dot x r of the nutating target"),
    "I_T": (NUTATION.inertia(), "the target inertia: Euler's equations give w_dot from the estimated w"),
    "omega_IT_T_design": (OMEGA0, "checked before the run: the hold at 18 m on the symmetry axis needs "
                                  "~2 mm/s2 (7 mN), within half the 50 mN thrust"),
    "sync_on": (True, "the reference is held in {R} (inertially) first, then synchronised with {T}"),
    "sync_t": (SYNC_T, "synchronise over 200-300 s at the 18 m hold point; no way out in this scenario"),
    "wp_n": (6, "six waypoints: start, filters converge, cross to the axis, hold, move in, hold"),
    "wp_t": (WP_T, "0-60 s hold at the start while the filters converge, 60-200 s cross 4.7 m to the axis "
                   "(in {R}), 200-400 s synchronise and hold at 18 m, 400-600 s move in, 600-900 s hold at 8 m"),
    "wp_r_T": (np.ravel(WP_R).tolist(), "start (in {T} at t0), hold points [0,18,0] and [0,8,0] m on the "
                                         "symmetry axis Y_T"),
}
NUT_ESTIMATOR = {
    "altitude_m": (500e3, "same orbit as the dynamics: the CW mean motion of the position filter"),
    "I_T": (NUTATION.inertia(), "same inertia as the dynamics (Euler's equations of the attitude filter)"),
    "m_C": (3.59, "chaser mass: known thrust F/m drives the position filter"),
    "r_CT_C0": ([0.0, -18.0, 0.0], "expected pose at the first image: the start point"),
    "q_TC0": (Q_TH0, "expected relative attitude at the first image ({C} = {H} at t0)"),
    "v_TC_H0": ([18.0 * N_ORBIT, 0.0, 0.0], "velocity guess: at rest in {I}"),
    "stereo_num_disparities": (80, "at 8 m the near face is ~62 px of disparity (f b / Z = 1015 px x 0.4 m "
                                   "/ 6.5 m): 80 covers it, the default 48 only down to ~11 m"),
}


def nutating_follow(stop_time: float = STOP) -> SystemStructure:
    """Scenario C with vision in the loop (dynamics, camera, estimator, controller).

    Parameters
    ----------
    stop_time : float
        End of the run [s].

    Returns
    -------
    SystemStructure
        The system written as ``systems/nutating_follow.ssd``.
    """
    return vision_closed_loop("nutating_follow", stop_time, NUT_DYNAMICS, NUT_ESTIMATOR, NUT_CONTROLLER)


def nutating_follow_truth(stop_time: float = STOP) -> SystemStructure:
    """Scenario C on true states (dynamics and controller): the baseline.

    Parameters
    ----------
    stop_time : float
        End of the run [s].

    Returns
    -------
    SystemStructure
        The system written as ``systems/nutating_follow_truth.ssd``.
    """
    return truth_feedback("nutating_follow_truth", stop_time, NUT_DYNAMICS, NUT_CONTROLLER)


BUILDERS = {"nutating_follow": nutating_follow, "nutating_follow_truth": nutating_follow_truth}


def write_all(folder: Path = SYSTEMS) -> list[Path]:
    """Write the scenario C systems into ``folder`` (:func:`rpo.systems.library.write_all`).

    Parameters
    ----------
    folder : path
        Where the ``<name>.ssd`` files go (default: ``systems/``).

    Returns
    -------
    list of Path
    """
    return write_systems(folder, BUILDERS)


if __name__ == "__main__":
    for path in write_all():
        print(f"wrote {path}")
