"""Issue 11's envelope metrics of one scenario A run: conditions and outcome.

The conditions are what the envelope study disperses, seen by the run at t0:
the prior's attitude and position errors, the Sun's angle from the boresight,
the range and the tumble rate. The outcome is judged against issue 11's
targets:

* **usable image**: the first processed image whose stereo gave ICP at least
  ``min_points`` points (the estimator's own minimum for a reliable image).
  It depends on the image and the stereo, not on whether the estimator
  trusted the fit, so an estimator that rejects everything cannot move the
  start of its own clock.
* **converged**: from some time ``t_c <= t_usable + 60 s`` to the end of the
  run, every sample has a valid estimate (``est_valid``) with attitude error
  <= 2 deg and position error <= 0.2 m. A run with no usable image, or that
  leaves the bounds again, has not converged. A usable image late in a short
  run leaves less than 60 s; the run is judged on what it has.
* **false reliable**: a measurement labelled reliable (fused) after which the
  estimate's attitude error exceeds 5 deg. The estimator does not output its
  raw ICP pose, so the estimate right after the fusion stands in for it; at
  initialisation the two are the same pose, while tracking a fit that far off
  would fail the NIS gate unless the filter were wrong too.

Both are judged at the estimator's own communication points only
(:func:`estimator_instants`). A slave stepped over ``[t, t + h]`` publishes its
state at ``t + h`` as soon as it has stepped, so the rows recorded inside the
step (every base step) hold an estimate of ``t + h`` against the truth at an
earlier time. At the envelope's 10 deg/s tumble and the 0.5 s estimator step
that lead alone reads as up to 4 deg of "error" that no estimator could
remove, and it turned 185 of 188 runs that ended within the bounds into
failures.
"""

from __future__ import annotations

import math

import numpy as np

from rpo.blocks.frames import angle_between
from rpo.blocks.scene.rig import R_LOS_C
from rpo.systems.reports.common import CONDITION_KEYS, SUMMARY_UNITS, vector

__all__ = ["ENVELOPE", "CONDITIONS", "EnvelopeTargets", "estimator_prior", "estimator_instants",
           "release_indices", "conditions", "outcome", "envelope_rows"]

#: Summary keys of the conditions (plotted as inputs by the campaign report), with units.
CONDITIONS = {k: SUMMARY_UNITS[k] for k in CONDITION_KEYS}

#: Every summary key written here, with its unit.
ENVELOPE = {k: SUMMARY_UNITS[k] for k in (*CONDITION_KEYS, "usable_images", "first_usable_time", "converged",
                                          "convergence_time", "false_reliable", "attitude_error_final",
                                          "position_error_final", "estimator_time_per_image")}

_LABELS = {
    "prior_attitude_error": "prior attitude error at t0 [deg]",
    "prior_position_error": "prior position error at t0 [m]",
    "sun_boresight_angle": "Sun angle from the boresight at t0 [deg]",
    "initial_range": "range at t0 [m]",
    "tumble_rate": "target tumble rate |omega_IT_T| at t0 [deg/s]",
    "usable_images": "usable images (enough stereo points)",
    "first_usable_time": "first usable image at [s]",
    "converged": "converged within 60 s of the first usable image (1 yes, 0 no)",
    "convergence_time": "converged after the first usable image by [s]",
    "false_reliable": "reliable measurements with attitude error > 5 deg",
    "attitude_error_final": "attitude error at the end [deg]",
    "position_error_final": "position error at the end [m]",
    "estimator_time_per_image": "estimator step wall time per image, acquisition included [s]",
}


class EnvelopeTargets:
    """Issue 11's convergence and false-reliable thresholds (SI and degrees)."""

    window_s = 60.0  # [s] from the first usable image
    attitude_deg = 2.0
    position_m = 0.2
    false_reliable_deg = 5.0


def estimator_prior(structure) -> tuple[np.ndarray, np.ndarray, int]:
    """The estimator's prior ``r_CT_C0``, ``q_TC0`` and its ``min_points``.

    Parameters
    ----------
    structure : SystemStructure
        The system as run (campaign and ``--set`` values applied).

    Returns
    -------
    r_CT_C0 : (3,) ndarray
        Prior chaser->target position in {C} [m].
    q_TC0 : (4,) ndarray
        Prior ``q_TC``, scalar-last.
    min_points : int
        Fewest ICP points of a reliable image.
    """
    from rpo.systems.structure import variables

    comp = structure.component("estimator")
    fmu_vars = variables(comp.fmu)

    def value(name: str) -> float:
        if name in comp.params:
            return float(comp.params[name])
        return float(fmu_vars[name].start)  # the FMU's default: the .ssd did not set it

    r = np.array([value(f"r_CT_C0[{i}]") for i in (1, 2, 3)])
    q = np.array([value(f"q_TC0[{i}]") for i in (1, 2, 3, 4)])
    return r, q, int(value("min_points"))


def estimator_instants(t: np.ndarray, step: float) -> np.ndarray:
    """Rows at which the estimator's output is the estimate of the row's time.

    Parameters
    ----------
    t : (N,) ndarray
        Recorded times [s], from the run's start.
    step : float
        The estimator's communication step [s].

    Returns
    -------
    (N,) bool ndarray
        True at ``t0 + k * step`` (to 1e-6 of a step), where the estimator has
        published the state at that very time and not yet stepped on.
    """
    k = (t - t[0]) / step
    return np.abs(k - np.round(k)) < 1e-6


def release_indices(s: np.ndarray) -> np.ndarray:
    """Sample indices at which a processed image's measurement appeared.

    Parameters
    ----------
    s : structured ndarray
        Recorded results with ``estimator.images_processed``.
    """
    n = s["estimator.images_processed"]
    new = np.flatnonzero(np.diff(n) > 0) + 1
    return np.concatenate([[0], new]) if n[0] > 0 else new  # t0: the picture of the initialisation


def conditions(s: np.ndarray, r_CT_C0: np.ndarray, q_TC0: np.ndarray) -> dict[str, float]:
    """The run's dispersed conditions at t0 (keys of :data:`CONDITIONS`).

    Parameters
    ----------
    s : structured ndarray
        Recorded results with the dynamics' ``r_CT_C``, ``q_TC``, ``sun_C``
        and ``omega_IT_T``.
    r_CT_C0 : (3,) ndarray
        The estimator's prior position in {C} [m].
    q_TC0 : (4,) ndarray
        The estimator's prior ``q_TC``, scalar-last.
    """
    r_true, q_true = vector(s, "dynamics.r_CT_C")[0], vector(s, "dynamics.q_TC", 4)[0]
    sun = vector(s, "dynamics.sun_C")[0]
    cos_sun = float(np.dot(sun, R_LOS_C) / np.linalg.norm(sun))
    return {"prior_attitude_error": math.degrees(angle_between(q_TC0, q_true)),
            "prior_position_error": float(np.linalg.norm(r_CT_C0 - r_true)),
            "sun_boresight_angle": math.degrees(math.acos(max(-1.0, min(1.0, cos_sun)))),
            "initial_range": float(np.linalg.norm(r_true)),
            "tumble_rate": math.degrees(float(np.linalg.norm(vector(s, "dynamics.omega_IT_T")[0])))}


def outcome(s: np.ndarray, att_deg: np.ndarray, pos_m: np.ndarray, min_points: int,
            targets: EnvelopeTargets = EnvelopeTargets(), instants: np.ndarray | None = None) -> dict[str, float]:
    """Usable images, convergence and false-reliable measurements of a run.

    Parameters
    ----------
    s : structured ndarray
        Recorded results with the estimator's ``images_processed``,
        ``n_points``, ``meas_reliable`` and ``est_valid``.
    att_deg, pos_m : (N,) ndarray
        Attitude [deg] and position [m] estimation errors per sample.
    min_points : int
        Points that make an image usable.
    targets : EnvelopeTargets
        The thresholds.
    instants : (N,) bool ndarray, optional
        The rows that are judged (:func:`estimator_instants`); a reliable
        measurement is judged at the first of them at or after its release.
        Default: every row.

    Returns
    -------
    dict
        The outcome keys of :data:`ENVELOPE` (``first_usable_time`` and
        ``convergence_time`` NaN when there is none).
    """
    t, new = s["time"], release_indices(s)
    judged = np.flatnonzero(np.ones(t.size, bool) if instants is None else instants)
    usable = new[s["estimator.n_points"][new] >= min_points]
    reliable = new[s["estimator.meas_reliable"][new] > 0.5]
    # each reliable measurement at the first judged row at or after its release (none after: dropped)
    at = np.searchsorted(judged, reliable)
    reliable_at = judged[at[at < judged.size]]
    last = judged[-1]
    out = {"usable_images": float(usable.size), "first_usable_time": math.nan, "converged": 0.0,
           "convergence_time": math.nan,
           "false_reliable": float(np.sum(att_deg[reliable_at] > targets.false_reliable_deg)),
           "attitude_error_final": float(att_deg[last]), "position_error_final": float(pos_m[last])}
    if usable.size == 0:
        return out
    t_u = float(t[usable[0]])
    within = (s["estimator.est_valid"] > 0.5) & (att_deg <= targets.attitude_deg) & (pos_m <= targets.position_m)
    outside = judged[~within[judged]]
    # t_c: the first judged sample after the last one outside the bounds (none: the end is outside)
    after = judged[judged > outside[-1]] if outside.size else judged
    out["first_usable_time"] = t_u
    if after.size:
        t_c = max(float(t[after[0]]), t_u)
        if t_c - t_u <= targets.window_s + 1e-9:
            out.update(converged=1.0, convergence_time=t_c - t_u)
    return out


# the recorded columns the envelope rows read (vectors by their first element)
_NEEDED = ("time", "estimator.images_processed", "estimator.n_points", "estimator.meas_reliable",
           "estimator.est_valid", "dynamics.r_CT_C[1]", "dynamics.q_TC[1]", "dynamics.sun_C[1]",
           "dynamics.omega_IT_T[1]")


def envelope_rows(structure, s: np.ndarray, att_deg: np.ndarray, pos_m: np.ndarray,
                  step_time: dict[str, float] | None = None) -> dict:
    """Summary rows (key -> ``(label, value)``) of the envelope metrics.

    Parameters
    ----------
    structure : SystemStructure
        The system as run.
    s : structured ndarray
        Recorded results.
    att_deg, pos_m : (N,) ndarray
        Attitude [deg] and position [m] estimation errors per sample.
    step_time : dict, optional
        Wall time [s] each component spent in its steps (the master's
        ``cpu_time``); the estimator's over the images processed is the
        cycle time (its predict-only steps add ~45 us each).

    Returns
    -------
    dict
        Empty when a column the rows read was not recorded.
    """
    missing = [c for c in _NEEDED if c not in (s.dtype.names or ())]
    if missing:  # a run recorded with --output-variables: the other rows still get written
        return {}
    r0, q0, min_points = estimator_prior(structure)
    est = structure.component("estimator")
    instants = estimator_instants(s["time"], est.step or structure.base_step)
    values = {**conditions(s, r0, q0), **outcome(s, att_deg, pos_m, min_points, instants=instants)}
    n_img = int(s["estimator.images_processed"][-1])
    spent = (step_time or {}).get("estimator")
    values["estimator_time_per_image"] = spent / n_img if spent is not None and n_img else math.nan
    return {k: (_LABELS[k], values[k]) for k in ENVELOPE}
