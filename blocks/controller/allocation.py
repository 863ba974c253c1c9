"""Thrust allocation to six one-sided thrusters (+X, -X, +Y, -Y, +Z, -Z in {C}).

Each body axis has a pair of thrusters pushing the chaser in ``+axis`` and
``-axis``; each delivers ``0 <= f <= F_max``. The commanded force of an axis
goes to the thruster on its side; the other one stays off (no opposing
firing: it wastes propellant).

Valves deliver impulses, not forces. Over one control step ``dt`` thruster
``j`` is on for ``t_on`` at ``F_max``:

* ``on_quantum > 0`` rounds ``t_on`` to that PWM resolution;
* ``min_impulse > 0`` is the minimum impulse bit: a request below it is
  rounded to 0 or to one bit (at half a bit).

The impulse lost or added by rounding is carried into the next step (error
feedback, as a sigma-delta modulator does), so the mean force over a few
steps equals the request and station keeping does not limit-cycle at one
bit. The carry is bounded by one quantum, and dropped when the axis changes
side, so it cannot wind up. Saturation (a request above ``F_max``) is not
carried. The mean force over the step is what the plant should receive.
"""

from __future__ import annotations

import numpy as np

# np.clip's own ufunc, called directly: the same bits for 1/3 of the call (np.clip
# goes through two Python wrappers, ~2 us, for a 3-vector on the control step's path)
_clip = getattr(np, "_core", getattr(np, "core", None)).umath.clip


class ThrusterAllocator:
    """Six-thruster allocation with PWM and minimum-impulse quantisation.

    Parameters
    ----------
    F_max : float
        Maximum force of each thruster [N].
    min_impulse : float
        Minimum impulse bit [N s]; 0 for ideal throttling.
    on_quantum : float
        On-time resolution [s]; 0 for a continuous on-time.
    """

    def __init__(self, F_max: float, min_impulse: float = 0.0, on_quantum: float = 0.0) -> None:
        self.F_max = float(F_max)
        self.min_impulse = float(min_impulse)
        self.on_quantum = float(on_quantum)
        self.carry = np.zeros(6)

    @property
    def quantised(self) -> bool:
        """Whether pulses are quantised (otherwise the force is exact)."""
        return self.min_impulse > 0.0 or self.on_quantum > 0.0

    def reset(self) -> None:
        """Forget the carried impulse (after a safe-mode coast)."""
        self.carry[:] = 0.0

    def allocate(self, F_cmd_C: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Thruster forces and the realised force for one step.

        Parameters
        ----------
        F_cmd_C : (3,) ndarray
            Commanded force in {C} [N].
        dt : float
            Hold interval of the command [s], > 0.

        Returns
        -------
        F_thr : (6,) ndarray
            Mean force of each thruster over ``dt`` [N], order +X,-X,+Y,-Y,+Z,-Z.
        F_C : (3,) ndarray
            Realised mean force in {C} [N]: ``F_thr[0::2] - F_thr[1::2]``.
        """
        F_thr, F_C = np.empty(6), np.empty(3)
        self.allocate_into(F_cmd_C, dt, F_thr, F_C)
        return F_thr, F_C

    def allocate_into(self, F_cmd_C: np.ndarray, dt: float, F_thr: np.ndarray, F_C: np.ndarray) -> None:
        """:meth:`allocate` into given arrays (the block's one output array: no copies).

        Parameters
        ----------
        F_cmd_C : (3,) ndarray
            Commanded force in {C} [N].
        dt : float
            Hold interval of the command [s], > 0.
        F_thr : (6,) ndarray
            Written: the mean force of each thruster [N].
        F_C : (3,) ndarray
            Written: the realised mean force in {C} [N].
        """
        _clip(F_cmd_C, 0.0, self.F_max, out=F_thr[0::2])
        _clip(-F_cmd_C, 0.0, self.F_max, out=F_thr[1::2])
        if self.min_impulse > 0.0 or self.on_quantum > 0.0:  # self.quantised, without the property call
            F_thr[:] = self._quantise(F_thr, dt)
        np.subtract(F_thr[0::2], F_thr[1::2], out=F_C)

    def _quantise(self, f_req: np.ndarray, dt: float) -> np.ndarray:
        J_max = self.F_max * dt
        # an axis that changed side drops the carry of the now idle thruster
        self.carry[f_req == 0.0] = 0.0
        J_req = np.minimum(f_req * dt + self.carry, J_max)
        J = np.maximum(J_req, 0.0)
        if self.on_quantum > 0.0:
            J_q = self.F_max * self.on_quantum
            J = np.minimum(np.round(J / J_q) * J_q, J_max)
        if self.min_impulse > 0.0:
            bit = min(self.min_impulse, J_max)
            J = np.where(J < bit, np.where(J >= 0.5 * bit, bit, 0.0), J)
        bound = max(self.min_impulse, self.F_max * self.on_quantum)
        self.carry = np.clip(J_req - J, -bound, bound)
        return J / dt
