"""The shipped systems, built with the Python API and written as ``.ssd`` files.

``python -m rpo.systems.library`` rewrites ``systems/*.ssd`` from these functions;
a test checks that the committed files are what the functions write, so the
Python description and the files never drift apart. Each parameter that the
paper leaves open carries a note: it becomes an XML comment beside the value
in the ``.ssd`` (the scenario file documents its own numbers).
"""

from __future__ import annotations

from pathlib import Path

from rpo.blocks.constants import R_E, mean_motion
from rpo.fmus.build import DEFAULT_OUT
from rpo.systems.replay_system import replay
from rpo.systems.ssp import write_ssd
from rpo.systems.structure import SystemStructure
from rpo.systems.wiring import connect_estimate_feedback, connect_truth_feedback, connect_vision

SYSTEMS = Path(__file__).resolve().parent
FMU = {name: DEFAULT_OUT / f"{cls}.fmu" for name, cls in
       (("dynamics", "RpoDynamics"), ("camera", "RpoCamera"), ("estimator", "RpoEstimator"),
        ("controller", "RpoController"))}

# the scenario numbers shared by the systems, with why each was chosen
ORBIT = {
    "altitude_m": (500e3, "LEO debris band; the paper gives no orbit: 500 km circular, n = 1.107e-3 rad/s"),
    "inclination_rad": (0.9005898940290741, "51.6 deg, a typical LEO inclination (affects J2 only)"),
}


def free_drift() -> SystemStructure:
    """Dynamics alone: the chaser released 18 m along-track from the target."""
    s = SystemStructure("free_drift", base_step=0.1, stop_time=1200.0)
    dyn = s.add("dynamics", FMU["dynamics"], 0.1)
    _set(dyn, ORBIT)
    _set(dyn, {
        "r_TC_H0": ([0.0, 18.0, 0.0], "released 18 m along-track (+Y_H) of the target, at rest in {H}: "
                                      "a CW equilibrium, so it drifts only through nonlinearity and J2"),
        "j2_on": (True, "J2 on: the differential J2 drift is what a free-drift run should show"),
    })
    return s


# -- the closed-loop manoeuvre (paper section 3.3) ------------------------------
N_ORBIT = mean_motion(R_E + 500e3)  # mean motion of the 500 km orbit [rad/s]
I_T = [1300.0, 0.0, 0.0, 0.0, 1700.0, 0.0, 0.0, 0.0, 2000.0]
I_T_NOTE = ("target inertia [kg m2]: a 3.0x2.5x2.0 m bus of ~1500 kg with paddle and antenna "
            "(uniform box ~1300/1700/2000); the paper gives none")
THRUST_MAX = 0.05  # N per axis, used by the plant and the allocator alike
THRUST_NOTE = ("50 mN per axis (cold-gas class for a 3.59 kg microsat): 0.014 m/s2, ~50x the relative "
               "gravity-gradient 3 n^2 r at 18 m; the same value in dynamics and controller")


# what each component is given in the manoeuvre, with why (truth_loop reuses the plant and controller)
PROXIMITY_DYNAMICS = {
    "r_TC_H0": ([0.0, 18.0, 0.0], "start at the station-keeping point [0,18,0] m of Table 1 ({T} = {H} at t0)"),
    "v_TC_H0": ([18.0 * N_ORBIT, 0.0, 0.0], "at rest in {T}: the target is inertially fixed, so in the "
                                             "rotating {H} the chaser moves at -n x r = [18 n, 0, 0] m/s"),
    "q_TH0": ([0.0, 0.0, 0.0, 1.0], "target axes along Hill axes at t0"),
    "omega_IT_T0": ([0.0, 0.0, 0.0], "the paper's target does not rotate (inertially fixed)"),
    "I_T": (I_T, I_T_NOTE),
    "q_CT0": ([0.0, 0.0, 0.0, 1.0], "chaser axes along the target's: the boresight -Y_C looks at the target"),
    "m_C": (3.59, "chaser mass, paper Table 2"),
    "thrust_max": ([THRUST_MAX] * 3, THRUST_NOTE),
    "sun_H0": ([0.0, 1.0, 0.0], "Sun toward +Y_T: sunlight travels along -Y_T (paper section 3.3), behind the camera"),
}
CAMERA = {"seed": (1, "read-noise seed of the run")}
PROXIMITY_ESTIMATOR = {
    "altitude_m": (500e3, "same orbit as the dynamics: the CW mean motion of the position filter"),
    "I_T": (I_T, "same inertia as the dynamics (Euler's equations of the attitude filter)"),
    "m_C": (3.59, "chaser mass: known thrust F/m drives the position filter"),
    "r_CT_C0": ([0.0, -18.0, 0.0], "expected pose at the first image: the station-keeping point"),
    "q_TC0": ([0.0, 0.0, 0.0, 1.0], "expected relative attitude at the first image"),
    "v_TC_H0": ([18.0 * N_ORBIT, 0.0, 0.0], "velocity guess: at rest in {T}"),
    "latency_s": (0.0, "image-processing latency; the paper's lab took 7-16 s, set e.g. 2.0 to study it"),
    "max_tumble_rate": (0.01, "the paper's target is inertially fixed (the campaign's residual tumble is 0.0115 "
                              "deg/s): 0.01 rad/s bounds it 50 times over, so the image after the first fix is "
                              "tracked, not acquired again"),
}
PROXIMITY_CONTROLLER = {
    "m_C": (3.59, "chaser mass, paper Table 2 (eq. 6)"),
    "thr_F_max": (THRUST_MAX, THRUST_NOTE),
}


def vision_closed_loop(name: str, stop_time: float, dynamics: dict, estimator: dict,
                       controller: dict) -> SystemStructure:
    """Dynamics, camera, estimator and controller in the loop (paper Fig. 4).

    Parameters
    ----------
    name : str
        System name.
    stop_time : float
        End of the run [s].
    dynamics, estimator, controller : dict
        Each component's parameters, name -> ``(value, note)``; the plant
        also gets :data:`ORBIT`, the camera :data:`CAMERA`.

    Returns
    -------
    SystemStructure
        The controller on the estimates, the plant on the controller.
    """
    s = SystemStructure(name, base_step=0.1, stop_time=stop_time)
    # declaration order = Gauss-Seidel stepping order: the camera samples the plant at t,
    # the estimate and command follow in the same tick, the dynamics applies it over [t, t+h]
    cam = s.add("camera", FMU["camera"], 5.0)
    # the filters predict at 0.2 s (25 predictions per image): the controller at 0.1 s
    # reads an estimate at most 0.1 s old (2 mm at the manoeuvre's 2 cm/s)
    est = s.add("estimator", FMU["estimator"], 0.2)
    ctl = s.add("controller", FMU["controller"], 0.1)
    dyn = s.add("dynamics", FMU["dynamics"], 0.1)
    s.initialization_order = ["dynamics", "camera", "estimator", "controller"]
    _set(dyn, ORBIT)
    _set(dyn, dynamics)
    _set(cam, CAMERA)
    _set(est, estimator)
    _set(ctl, controller)
    connect_vision(s)
    connect_estimate_feedback(s)
    return s


def truth_feedback(name: str, stop_time: float, dynamics: dict, controller: dict) -> SystemStructure:
    """Dynamics and controller with true states (no vision): the design loop.

    Parameters
    ----------
    name : str
        System name.
    stop_time : float
        End of the run [s].
    dynamics, controller : dict
        Each component's parameters, name -> ``(value, note)``; the plant
        also gets :data:`ORBIT`.

    Returns
    -------
    SystemStructure
        The controller on the plant's true state, the plant on the controller.
    """
    s = SystemStructure(name, base_step=0.1, stop_time=stop_time)
    dyn = s.add("dynamics", FMU["dynamics"], 0.1)
    ctl = s.add("controller", FMU["controller"], 0.1)
    _set(dyn, ORBIT)
    _set(dyn, dynamics)
    _set(ctl, controller)
    connect_truth_feedback(s)
    return s


def proximity(stop_time: float = 1000.0) -> SystemStructure:
    """Dynamics, camera, estimator and controller in the loop (paper Fig. 4, §3.3).

    Parameters
    ----------
    stop_time : float
        End of the run [s].

    Returns
    -------
    SystemStructure
        The system written as ``systems/proximity.ssd``.
    """
    return vision_closed_loop("proximity", stop_time, PROXIMITY_DYNAMICS, PROXIMITY_ESTIMATOR,
                              PROXIMITY_CONTROLLER)


def truth_loop(stop_time: float = 1000.0) -> SystemStructure:
    """Dynamics and controller with true states (no vision): the design loop of issue 4.

    Parameters
    ----------
    stop_time : float
        End of the run [s].

    Returns
    -------
    SystemStructure
        The system written as ``systems/truth_loop.ssd``: the plant and
        controller parameters of :func:`proximity`.
    """
    return truth_feedback("truth_loop", stop_time, PROXIMITY_DYNAMICS, PROXIMITY_CONTROLLER)


# -- motion estimation of a tumbling target (paper section 2.6, Fig. 7-8) ------------
TUMBLE = [0.008, -0.010, 0.012]  # rad/s, |omega| = 1.0 deg/s


def motion_estimation(stop_time: float = 100.0, name: str = "motion_estimation") -> SystemStructure:
    """Dynamics, camera and estimator; chaser held ~18.7 m from a tumbling target.

    Parameters
    ----------
    stop_time : float
        End of the run [s].
    name : str
        System name (``motion_estimation_long`` reuses it over 600 s).

    Returns
    -------
    SystemStructure
        Scenario A of the paper (§2.6), written as ``systems/<name>.ssd``.
    """
    s = SystemStructure(name, base_step=0.1, stop_time=stop_time)
    cam = s.add("camera", FMU["camera"], 5.0)
    est = s.add("estimator", FMU["estimator"], 0.5)
    dyn = s.add("dynamics", FMU["dynamics"], 0.1)
    s.initialization_order = ["dynamics", "camera", "estimator"]
    # the camera samples the plant at the start of its step: stepped first it images the
    # state at t (the topological order would step the dynamics first and hand it t + h)
    s.stepping_order = ["camera", "estimator", "dynamics"]
    _set(dyn, ORBIT)
    _set(dyn, {
        "r_TC_H0": ([0.0, 18.7, 0.0], "the paper's 1870 mm lab range x10, along-track: a CW equilibrium "
                                       "(the chaser stays put in {H} with no thrust)"),
        "omega_IT_T0": (TUMBLE, "tumbling target, 1.0 deg/s about a skew axis (paper Fig. 8 shows a few deg/s)"),
        "I_T": (I_T, I_T_NOTE),
        "omega_IC_C0": ([0.0, 0.0, N_ORBIT], "chaser turning with {H} at the orbit rate: the camera keeps "
                                             "looking at the target without control"),
        "sun_H0": ([0.3, 1.0, 0.4], "Sun behind and above the camera, off-axis: shading varies as it tumbles"),
    })
    _set(cam, CAMERA)
    _set(est, {
        "altitude_m": (500e3, "same orbit as the dynamics"),
        "I_T": (I_T, "same inertia as the dynamics"),
        "r_CT_C0": ([0.0, -18.7, 0.0], "expected pose at the first image"),
        "q_TC0": ([0.0, 0.0, 0.0, 1.0], "expected relative attitude at the first image"),
    })
    connect_vision(s)
    return s


def motion_estimation_long() -> SystemStructure:
    """Scenario A over 600 s (ten minutes of tumbling)."""
    return motion_estimation(600.0, "motion_estimation_long")


def _set(component, values: dict) -> None:
    for name, (value, note) in values.items():
        if isinstance(value, (list, tuple)):
            for i, v in enumerate(value, start=1):
                component.params[f"{name}[{i}]"] = v
        else:
            component.params[name] = value
        component.notes[name] = note


BUILDERS = {"free_drift": free_drift, "proximity": proximity, "truth_loop": truth_loop,
            "motion_estimation": motion_estimation, "motion_estimation_long": motion_estimation_long,
            "replay": replay}


def write_all(folder: Path = SYSTEMS, builders: dict | None = None) -> list[Path]:
    """Write every shipped system into ``folder`` (FMU paths relative to it).

    Parameters
    ----------
    folder : path
        Where the ``<name>.ssd`` files go (default: ``systems/``).
    builders : dict, optional
        System name -> function returning its ``SystemStructure``
        (default: :data:`BUILDERS`).

    Returns
    -------
    list of Path
        The files written, in ``builders`` order.
    """
    builders = BUILDERS if builders is None else builders
    return [write_ssd(build(), Path(folder) / f"{name}.ssd") for name, build in builders.items()]


if __name__ == "__main__":
    for path in write_all():
        print(f"wrote {path}")
