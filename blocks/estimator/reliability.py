"""Reliable / unreliable classification of each image's measurement.

An image's ICP pose is *reliable*, and fused into the filters, only if every
check below passes, in this order (the first failure names the reason):

1. the image pair decoded, has the rig's size and the stereo matcher found
   points (``no image``, ``bad image``, ``no stereo points``);
2. ICP reported success (``icp: <its reason>``);
3. ICP used at least ``min_points`` measured points;
4. ICP's RMS residual is at most ``max_residual``;
5. once the filters run: the position and the attitude innovations each pass
   a chi-square gate on their NIS at ``gate_probability`` (3 dof each).

Checks 1-4 are the paper's reliable/unreliable classification (Fig. 8); the
gate (5) rejects ICP solutions that converged to a wrong local minimum far
from the prediction. An unreliable measurement is not fused: the filters coast.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    """

    min_points: int = 100
    max_residual: float = 0.2
    gate_probability: float = 0.999
    reference_range: float = 20.0

    def residual_limit(self, range_m: float | None = None) -> float:
        """Largest accepted ICP RMS residual at a range [m] (``max_residual`` up to ``reference_range``)."""
        if range_m is None or not range_m > self.reference_range:
            return self.max_residual
        return self.max_residual * range_m / self.reference_range

    def __post_init__(self) -> None:
        if not 0.0 < self.gate_probability < 1.0:
            raise ValueError(f"gate_probability must be in (0, 1), got {self.gate_probability}")


def gate_threshold(probability: float, dof: int = 3) -> float:
    """Chi-square NIS threshold holding ``probability`` of a consistent filter's NIS."""
    return float(2.0 * gammaincinv(dof / 2.0, probability))  # = scipy.stats.chi2.ppf, bit for bit


@dataclass(frozen=True)
class Classification:
    """Outcome of the classification of one image's measurement."""

    reliable: bool
    reason: str  #: "ok" or the first failed check
    initialised: bool = False  #: the filters were (re)initialised from it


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


def classify_gate(nis_position: float, nis_attitude: float, config: ReliabilityConfig) -> Classification:
    """Check 5: chi-square gates (3 dof) on the two filters' NIS."""
    limit = gate_threshold(config.gate_probability, 3)
    if not nis_position <= limit:
        return Classification(False, f"position gate: NIS {nis_position:.3g} > {limit:.3g}")
    if not nis_attitude <= limit:
        return Classification(False, f"attitude gate: NIS {nis_attitude:.3g} > {limit:.3g}")
    return Classification(True, "ok")
