"""Reliable / unreliable classification of each image's measurement.

An image's ICP pose is *reliable*, and fused into the filters, only if every
check below passes, in this order (the first failure names the reason):

1. the image pair decoded, has the rig's size and the stereo matcher found
   points (``no image``, ``bad image``, ``no stereo points``);
2. ICP reported success (``icp: <its reason>``);
3. ICP used at least ``min_points`` measured points;
4. ICP's RMS residual is at most ``max_residual``;
4b. the fit determines every rotation: the largest attitude standard deviation
   of its covariance (:mod:`rpo.blocks.estimator.fit_covariance`) is at most
   ``max_fit_sigma_deg`` (``fit unobservable``);
5. once the filters run: the position and the attitude innovations each pass
   a chi-square gate on their NIS at ``gate_probability`` (3 dof each).

Checks 1-4 are the paper's reliable/unreliable classification (Fig. 8); the
gate (5) rejects ICP solutions that converged to a wrong local minimum far
from the prediction. An unreliable measurement is not fused: the filters coast.

A measurement that passed every check is fused, but it is *labelled*
reliable (output ``meas_reliable``) only when the estimate after it is
trusted (:func:`is_trusted`): with the attitude error covariance ``P`` after
the fusion, ``lambda_max(P) chi2_3(p) <= confidence_deg^2``. As
``|e|^2 <= lambda_max(P) e^T P^-1 e`` and ``e^T P^-1 e`` is chi-square with
3 dof for a consistent filter, a labelled estimate is more than
``confidence_deg`` off with probability below ``1 - p``. A fix that
initialises the filters at 35 m (ICP noise ~2.5 deg per axis) is fused but
not labelled; it is labelled once enough images have been averaged. A fix
that (re)initialised the filters is never labelled: it was gated against
nothing (:meth:`rpo.blocks.estimator.fusion.Fusion.fuse`). The track state
follows fusion, not the label.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import gammaincinv  # chi2.ppf's own formula: scipy.stats costs ~0.4 s of start-up


@dataclass(frozen=True)
class ReliabilityConfig:
    """Thresholds of the classification.

    Parameters
    ----------
    min_points : int
        Fewest measured points ICP must use.
    max_residual : float
        Largest accepted ICP RMS residual [m].
    gate_probability : float
        Probability mass inside the NIS gate of each filter, in (0, 1).
    reference_range : float
        Range at which ``max_residual`` holds [m]; beyond it the limit grows
        in proportion to the range (stereo depth noise grows as range^2, the
        lateral as range: the residual mixes both).
    confidence_deg : float
        Largest attitude error of a labelled-reliable estimate [deg] (issue
        11's false-reliable bound, 5 deg).
    confidence_probability : float
        Probability, in (0, 1), with which a labelled estimate is within
        ``confidence_deg`` (issue 11: at most 0.5 % false reliable).
    max_fit_sigma_deg : float
        Largest attitude standard deviation of a fit's own covariance up to
        ``reference_range`` [deg]; beyond it the limit grows as range^2, the
        stereo depth noise. A fit over one face, or one that converged on
        few faces, leaves a rotation unobservable: its covariance says so, and
        the rest of its attitude is not to be trusted either. Measured on 12
        envelope runs (181 fits): every fit with a largest standard deviation
        above 12 deg at 6-10 m was 8-148 deg off; correct fits at 36 m reach 11.5 deg.
    """

    min_points: int = 100
    max_residual: float = 0.2
    gate_probability: float = 0.999
    reference_range: float = 20.0
    confidence_deg: float = 5.0
    confidence_probability: float = 0.995
    max_fit_sigma_deg: float = 8.0

    def residual_limit(self, range_m: float | None = None) -> float:
        """Largest accepted ICP RMS residual at a range [m] (``max_residual`` up to ``reference_range``)."""
        return self._grown(self.max_residual, range_m, 1)

    def fit_sigma_limit(self, range_m: float | None = None) -> float:
        """Largest accepted attitude std of a fit at a range [deg] (``max_fit_sigma_deg`` up to ``reference_range``)."""
        return self._grown(self.max_fit_sigma_deg, range_m, 2)

    def _grown(self, limit: float, range_m: float | None, power: int) -> float:
        """``limit`` up to ``reference_range``, times (range / reference_range)^power beyond it."""
        if range_m is None or not range_m > self.reference_range:
            return limit
        return limit * (range_m / self.reference_range) ** power

    def __post_init__(self) -> None:
        if not 0.0 < self.gate_probability < 1.0:
            raise ValueError(f"gate_probability must be in (0, 1), got {self.gate_probability}")
        if not 0.0 < self.confidence_probability < 1.0:
            raise ValueError(f"confidence_probability must be in (0, 1), got {self.confidence_probability}")
        if not self.confidence_deg > 0.0:
            raise ValueError(f"confidence_deg must be > 0 deg, got {self.confidence_deg}")
        if not self.max_fit_sigma_deg > 0.0:
            raise ValueError(f"max_fit_sigma_deg must be > 0 deg, got {self.max_fit_sigma_deg}")


def gate_threshold(probability: float, dof: int = 3) -> float:
    """Chi-square NIS threshold holding ``probability`` of a consistent filter's NIS."""
    return float(2.0 * gammaincinv(dof / 2.0, probability))  # = scipy.stats.chi2.ppf, bit for bit


@dataclass(frozen=True)
class Classification:
    """Outcome of the classification of one image's measurement."""

    reliable: bool  #: passed every check and was fused (the track state follows this)
    reason: str  #: "ok" or the first failed check
    initialised: bool = False  #: the filters were (re)initialised from it
    trusted: bool = True  #: the estimate after it is within the confidence bound (:func:`is_trusted`)

    @property
    def labelled(self) -> bool:
        """The ``meas_reliable`` label: fused and trusted."""
        return self.reliable and self.trusted


def classify_icp(ok: bool, reason: str, n_used: int, residual: float,
                 config: ReliabilityConfig, range_m: float | None = None) -> Classification:
    """Checks 2-4 (ICP outcome, points used, residual), before any gating.

    Parameters
    ----------
    ok : bool
        ICP's own success flag.
    reason : str
        ICP's reason string (quoted on failure).
    n_used : int
        Measured points ICP used in its last iteration.
    residual : float
        ICP RMS residual [m].
    config : ReliabilityConfig
        Thresholds.
    range_m : float, optional
        Measured range [m]: scales the residual limit
        (:meth:`ReliabilityConfig.residual_limit`).
    """
    if not ok:
        return Classification(False, f"icp: {reason}")
    if n_used < config.min_points:
        return Classification(False, f"icp used {n_used} points < {config.min_points}")
    limit = config.residual_limit(range_m)
    if not residual <= limit:  # also catches NaN
        return Classification(False, f"icp residual {residual:.3g} m > {limit:.3g} m")
    return Classification(True, "ok")


def classify_fit(R_att: np.ndarray | None, config: ReliabilityConfig, range_m: float | None = None) -> Classification:
    """Check 4b: every rotation determined by the fit (its covariance's largest std within the limit).

    Parameters
    ----------
    R_att : (3, 3) ndarray or None
        The fit's attitude covariance [rad^2]; None (not computed) passes.
    config : ReliabilityConfig
        ``max_fit_sigma_deg`` and its growth with range.
    range_m : float, optional
        Measured range [m].
    """
    if R_att is None:
        return Classification(True, "ok")
    sd = float(np.degrees(np.sqrt(max(float(np.max(np.linalg.eigvalsh(R_att))), 0.0)))) \
        if np.all(np.isfinite(R_att)) else np.inf
    limit = config.fit_sigma_limit(range_m)
    if not sd <= limit:
        return Classification(False, f"fit unobservable: attitude std up to {sd:.3g} deg > {limit:.3g} deg")
    return Classification(True, "ok")


def classify_gate(nis_position: float, nis_attitude: float, config: ReliabilityConfig) -> Classification:
    """Check 5: chi-square gates (3 dof) on the two filters' NIS."""
    limit = gate_threshold(config.gate_probability, 3)
    if not nis_position <= limit:
        return Classification(False, f"position gate: NIS {nis_position:.3g} > {limit:.3g}")
    if not nis_attitude <= limit:
        return Classification(False, f"attitude gate: NIS {nis_attitude:.3g} > {limit:.3g}")
    return Classification(True, "ok")


def is_trusted(P_att: np.ndarray, config: ReliabilityConfig) -> bool:
    """Whether an attitude estimate is within ``confidence_deg`` at ``confidence_probability``.

    Parameters
    ----------
    P_att : (3, 3) ndarray
        Attitude error covariance of the estimate [rad^2] (any frame).
    config : ReliabilityConfig
        The bound and its probability.

    Returns
    -------
    bool
        ``lambda_max(P_att) chi2_3(p) <= confidence^2`` (module docstring); False for
        a non-finite covariance.
    """
    lam = float(np.max(np.linalg.eigvalsh(0.5 * (P_att + P_att.T)))) if np.all(np.isfinite(P_att)) else np.inf
    bound = np.radians(config.confidence_deg) ** 2
    return bool(lam * gate_threshold(config.confidence_probability, 3) <= bound)
