"""The sliding-mode controller block: guidance, eqs. 6-16, allocation.

Timing (sample and hold): ``step(t, dt, u)`` samples ``u`` once and returns
the command held over the *next* interval ``[t + dt, t + 2 dt]``, computed
with the guidance reference at ``t + dt``. In a Gauss-Seidel master that
steps the dynamics before the controller, ``u`` is the plant state at
``t + dt``, so the command has no extra delay; under Jacobi it is one step
old. ``initialize(t0, u)`` returns the command for ``[t0, t0 + dt]``.

Safe behaviour (never raises on bad *values*, never outputs NaN): when
``est_valid`` is false or any estimate input (``r_CT_C``, ``v_TC_C``,
``q_TC``, ``omega_IT_T``) is not finite, or the estimate is degenerate
(``|q_TC| ~ 0``, ``|r_CT_C| < 1 mm``), the chaser coasts (``F_C = 0``: a
stale or broken estimate must not be integrated into a velocity) and the
wheels damp the gyro rate (``T = -alpha_a I w/(|w| + eps_a)``), which holds
the camera roughly where it last pointed so the estimator can re-acquire.
A non-finite gyro gives ``T_C = 0``. ``safe_mode`` is then true; ``S_p``,
``S_a``, ``r_e_C`` and ``theta_LOS`` hold their last valid values.

Truth feedback for design work is a wiring choice, not a parameter: connect
the dynamics' ``r_CT_C, v_TC_C, q_TC, omega_IT_T, omega_IC_C`` to these
inputs of the same names instead of the estimator's ``*_est`` outputs.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from rpo.blocks.controller import sliding_mode as sm
from rpo.blocks.controller.allocation import ThrusterAllocator
from rpo.blocks.controller.guidance import WaypointTable
from rpo.blocks.controller.spec import ATT_LAW_LOS_RATE, POS_LAW_ACC_FF, POS_LAW_PAPER, SPEC
from rpo.blocks.frames import dcm
from rpo.blocks.ports import Block, coerce
from rpo.blocks.scene.rig import R_LOS_C

_ESTIMATES = ("r_CT_C", "v_TC_C", "q_TC", "omega_IT_T")


class ControllerBlock(Block):
    """Sliding-mode position/attitude controller (Terui §3.1-3.2).

    Parameters
    ----------
    params : mapping, optional
        Values for the parameters of :data:`rpo.blocks.controller.spec.SPEC`.

    Raises
    ------
    ParameterError
        A gain or boundary layer <= 0, a waypoint table out of order, etc.
    """

    accepts_bad_inputs = True  # NaN or unreadable inputs: flagged and coasted, never an FMI error

    spec = SPEC

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        super().__init__(params)
        p = self.params
        self.table = WaypointTable.from_params(p["wp_n"], p["wp_t"], p["wp_r_T"])
        self.alloc = ThrusterAllocator(p["thr_F_max"], p["thr_min_impulse"], p["thr_on_quantum"])
        self._last = self._zero_diagnostics()

    # -- Block contract -----------------------------------------------------
    def initialize(self, t0: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Reset and return the command for ``[t0, t0 + dt_ctrl]``."""
        self.alloc.reset()
        self._last = self._zero_diagnostics()
        return self.control(float(t0), self.params["dt_ctrl"], self.accept_inputs(u))

    def step(self, t: float, dt: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Sample ``u``; return the command held over ``[t + dt, t + 2 dt]``."""
        return self.control(float(t) + float(dt), float(dt), self.accept_inputs(u))

    @classmethod
    def accept_inputs(cls, u: Mapping[str, Any]) -> dict[str, Any]:
        """Coerce inputs by size and type, letting NaN through (handled as unsafe).

        Raises
        ------
        PortError
            Only for a wrong size or type (a wiring error, not a value).
        """
        return {p.name: coerce(p, u[p.name], check_finite=False) if p.name in u else p.default_value()
                for p in cls.spec.inputs}

    # -- the control law ----------------------------------------------------
    def control(self, time: float, hold: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Command for the interval starting at ``time``, held for ``hold``.

        Parameters
        ----------
        time : float
            Time at which the command starts to act [s] (guidance time).
        hold : float
            Hold interval [s] (for the thruster pulses).
        u : mapping
            Inputs, as returned by :meth:`accept_inputs`.

        Returns
        -------
        dict
            Every output port of the spec.
        """
        p = self.params
        r_req, v_req, a_req = self.table.reference(time)
        out = {"r_req_T": r_req, "v_req_T": v_req}
        w_C = u["omega_IC_C"]
        gyro_ok = bool(np.all(np.isfinite(w_C)))
        q_TC = self._usable_estimate(u)
        if q_TC is None:
            self.alloc.reset()
            F_cmd = np.zeros(3)
            T_cmd = sm.reaching_law(w_C, p["alpha_a"], p["I_C"], p["eps_a"]) if gyro_ok else np.zeros(3)
            out.update(self._last, safe_mode=True)
        else:
            D_CT = dcm(q_TC).T
            F_cmd, diag_p = self._position(u, D_CT, r_req, v_req, a_req)
            T_cmd, diag_a = self._attitude(u, D_CT, q_TC, w_C)
            if not gyro_ok:
                T_cmd = np.zeros(3)
                diag_a["S_a"] = self._last["S_a"]
            self._last = {**diag_p, **diag_a}
            out.update(self._last, safe_mode=not gyro_ok)
        F_thr, F_C = self.alloc.allocate(F_cmd, hold)
        out.update(F_C=F_C, F_thr=F_thr, T_C=np.clip(T_cmd, -p["T_max"], p["T_max"]))
        return out

    def _position(self, u, D_CT, r_req, v_req, a_req):
        p = self.params
        law = p["pos_law"]
        r_e, v_e = sm.position_errors(u["r_CT_C"], u["v_TC_C"], D_CT, u["omega_IT_T"], r_req,
                                      None if law == POS_LAW_PAPER else v_req)
        S_p = v_e + p["k_p"] * r_e
        F = sm.reaching_law(S_p, p["alpha_p"], p["m_C"], p["eps_p"])
        if law == POS_LAW_ACC_FF:
            F = F + p["m_C"] * sm.reference_acceleration(D_CT, u["omega_IT_T"], r_req, v_req, a_req)
        return F, {"S_p": S_p, "r_e_C": r_e}

    def _attitude(self, u, D_CT, q_TC, w_C):
        p = self.params
        theta, q_e = sm.los_error(u["r_CT_C"], R_LOS_C)
        w_ref = sm.rate_reference(D_CT, u["omega_IT_T"], u["r_CT_C"], u["v_TC_C"], R_LOS_C,
                                  p["att_law"] == ATT_LAW_LOS_RATE)
        S_a = sm.attitude_surface(w_C - w_ref, q_e, q_TC, p["k_a1"], p["k_a2"])
        return sm.reaching_law(S_a, p["alpha_a"], p["I_C"], p["eps_a"]), {"S_a": S_a, "theta_LOS": theta}

    @staticmethod
    def _usable_estimate(u: Mapping[str, Any]) -> np.ndarray | None:
        """Normalised ``q_TC`` if the estimate may be used, else ``None``."""
        if not u["est_valid"]:
            return None
        if not all(np.all(np.isfinite(u[name])) for name in _ESTIMATES):
            return None
        q = u["q_TC"]
        nq = math.sqrt(q @ q)
        r = u["r_CT_C"]
        if nq < 1e-6 or math.sqrt(r @ r) < 1e-3:
            return None
        return q / nq

    @staticmethod
    def _zero_diagnostics() -> dict[str, Any]:
        return {"S_p": np.zeros(3), "S_a": np.zeros(3), "r_e_C": np.zeros(3), "theta_LOS": 0.0}
