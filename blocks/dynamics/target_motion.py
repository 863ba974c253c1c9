"""Target motion from physical parameters: a nutating axisymmetric body, a tumble.

The dynamics block integrates the target's torque-free attitude (Euler's
equations, RK4) from ``q_TH0``, ``omega_IT_T0`` and ``I_T``. This module turns
the numbers a scenario is described by (spin rate, nutation half-angle,
inertia ratio) into those three parameters, and gives the analytic
torque-free solution of the axisymmetric body the integration is tested
against.

Axisymmetric body, symmetry axis ``e_a`` with moment ``I_a``, transverse
moment ``I_t`` (``I_a > I_t``: oblate, a major-axis spin). With the spin
``omega_3 = omega . e_a`` and the nutation half-angle ``theta`` between
``e_a`` and the angular momentum ``H``:

* transverse rate ``omega_t = I_a omega_3 tan(theta) / I_t`` (constant size);
* body cone: in {T}, ``omega`` turns about ``e_a`` at
  ``lambda = (I_a - I_t) / I_t * omega_3``;
* space cone: in {I}, ``e_a`` turns about ``H`` at
  ``phi_dot = I_a omega_3 / (I_t cos theta)``; ``theta`` stays constant.

References
----------
Wie, *Space Vehicle Dynamics and Control*, 2nd ed., §6.4 (torque-free
axisymmetric body); Terui's closing goal, "the chaser following nutating
satellite".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rpo.blocks import frames
from rpo.blocks.errors import ParameterError


@dataclass(frozen=True)
class Nutation:
    """An axisymmetric target spinning with a nutation half-angle.

    Parameters
    ----------
    spin_rate : float
        ``omega_3``, the rate component along the symmetry axis [rad/s].
    nutation_angle : float
        Half-angle ``theta`` between the symmetry axis and ``H`` [rad],
        in ``[0, pi/2)``.
    I_t : float
        Transverse principal moment [kg m^2].
    inertia_ratio : float
        ``I_a / I_t``, symmetry-axis over transverse moment (> 0).
    axis : int
        The {T} axis (0, 1, 2 = X, Y, Z) that is the symmetry axis.
    """

    spin_rate: float
    nutation_angle: float
    I_t: float
    inertia_ratio: float
    axis: int = 1

    def __post_init__(self) -> None:
        problems = []
        if not 0.0 <= self.nutation_angle < 0.5 * math.pi:
            problems.append(f"nutation_angle must lie in [0, pi/2) rad, got {self.nutation_angle!r}")
        if not self.I_t > 0.0:
            problems.append(f"I_t must be > 0 kg m2, got {self.I_t!r}")
        if not self.inertia_ratio > 0.0:
            problems.append(f"inertia_ratio must be > 0, got {self.inertia_ratio!r}")
        if self.axis not in (0, 1, 2):
            problems.append(f"axis must be 0, 1 or 2, got {self.axis!r}")
        if not math.isfinite(self.spin_rate):
            problems.append(f"spin_rate must be finite, got {self.spin_rate!r}")
        if problems:
            raise ParameterError("target nutation: " + "; ".join(problems))

    @property
    def I_a(self) -> float:
        """Symmetry-axis moment ``I_a`` [kg m^2]."""
        return self.inertia_ratio * self.I_t

    @property
    def transverse_rate(self) -> float:
        """``omega_t = I_a omega_3 tan(theta) / I_t`` [rad/s]."""
        return self.inertia_ratio * self.spin_rate * math.tan(self.nutation_angle)

    @property
    def body_cone_rate(self) -> float:
        """``lambda = (I_a - I_t) / I_t * omega_3`` [rad/s], omega about e_a in {T}."""
        return (self.inertia_ratio - 1.0) * self.spin_rate

    @property
    def space_cone_rate(self) -> float:
        """``phi_dot = I_a omega_3 / (I_t cos theta)`` [rad/s], e_a about H in {I}."""
        return self.inertia_ratio * self.spin_rate / math.cos(self.nutation_angle)

    def inertia(self) -> list[float]:
        """``I_T`` as the dynamics block's row-major 3x3 [kg m^2]."""
        d = [self.I_t] * 3
        d[self.axis] = self.I_a
        return np.diag(d).ravel().tolist()

    def _axes(self) -> tuple[int, int]:
        # (a, t, t2) in cyclic order, so Euler's equations keep their sign pattern
        return (self.axis + 1) % 3, (self.axis + 2) % 3

    def omega_T(self, t: float) -> np.ndarray:
        """Analytic ``omega_IT_T`` at ``t`` [rad/s], (3,): the body cone.

        At ``t = 0`` the transverse part lies along the first transverse axis
        (``(axis + 1) % 3``).
        """
        i, j = self._axes()
        w = np.zeros(3)
        w[self.axis] = self.spin_rate
        lam_t = self.body_cone_rate * t
        w[i] = self.transverse_rate * math.cos(lam_t)
        w[j] = self.transverse_rate * math.sin(lam_t)
        return w

    def initial_state(self, h_H: np.ndarray, u_H: np.ndarray) -> tuple[list[float], list[float]]:
        """``q_TH0`` and ``omega_IT_T0`` with ``H`` along ``h_H``.

        Parameters
        ----------
        h_H : (3,) ndarray
            Direction of the angular momentum in {H} (normalised here).
        u_H : (3,) ndarray
            A direction in {H} not along ``h_H``: at t0 the symmetry axis is
            tilted by ``theta`` from ``h_H`` away from ``u_H``
            (``e_a = cos(theta) h - sin(theta) u``, ``u`` made normal to ``h``).

        Returns
        -------
        q_TH0 : list of 4 float
            Target attitude relative to {H}, scalar-last.
        omega_IT_T0 : list of 3 float
            ``omega`` at t0 in {T} [rad/s]; :meth:`omega_T` at 0.

        Raises
        ------
        ParameterError
            ``h_H`` zero or ``u_H`` along it.
        """
        h = np.asarray(h_H, dtype=float)
        nh = float(np.linalg.norm(h))
        if nh < 1e-12:
            raise ParameterError(f"target nutation: h_H must be non-zero, got {h.tolist()}")
        h = h / nh
        u = np.asarray(u_H, dtype=float) - (np.asarray(u_H, dtype=float) @ h) * h
        if np.linalg.norm(u) < 1e-9:
            raise ParameterError(f"target nutation: u_H must not lie along h_H, got {np.asarray(u_H).tolist()}")
        u = u / np.linalg.norm(u)
        c, s = math.cos(self.nutation_angle), math.sin(self.nutation_angle)
        i, j = self._axes()
        # columns of D_HT are the {T} axes in {H}; H in {T} is cos(theta) e_a + sin(theta) e_i
        D_HT = np.zeros((3, 3))
        D_HT[:, self.axis] = c * h - s * u
        D_HT[:, i] = s * h + c * u
        D_HT[:, j] = np.cross(D_HT[:, self.axis], D_HT[:, i])
        q_TH = frames.canonical(frames.quat(D_HT.T))
        return q_TH.tolist(), self.omega_T(0.0).tolist()


def tumble(rate: float, axis_T: np.ndarray, principal: np.ndarray) -> tuple[list[float], list[float]]:
    """``omega_IT_T0`` and ``I_T`` of a general torque-free tumble.

    Parameters
    ----------
    rate : float
        ``|omega|`` at t0 [rad/s].
    axis_T : (3,) ndarray
        Direction of ``omega`` at t0 in {T} (normalised here).
    principal : (3,) ndarray
        Principal moments along the {T} axes [kg m^2], each > 0 and meeting
        the triangle inequality (a physical body).

    Returns
    -------
    omega_IT_T0 : list of 3 float
        Initial rate in {T} [rad/s].
    I_T : list of 9 float
        Diagonal inertia, row-major [kg m^2]. The dynamics block integrates
        Euler's equations from these (no closed form is used).

    Raises
    ------
    ParameterError
        A zero axis, a non-positive moment, or moments no body can have.
    """
    a = np.asarray(axis_T, dtype=float)
    Im = np.asarray(principal, dtype=float)
    problems = []
    if a.shape != (3,) or np.linalg.norm(a) < 1e-12:
        problems.append(f"axis_T must be a non-zero 3-vector, got {a.tolist()}")
    if Im.shape != (3,) or np.any(Im <= 0.0):
        problems.append(f"principal moments must be 3 values > 0 kg m2, got {Im.tolist()}")
    elif 2.0 * Im.max() > Im.sum() * (1.0 + 1e-12):
        problems.append(f"principal moments {Im.tolist()} break the triangle inequality (no real body)")
    if problems:
        raise ParameterError("target tumble: " + "; ".join(problems))
    return (rate * a / np.linalg.norm(a)).tolist(), np.diag(Im).ravel().tolist()

