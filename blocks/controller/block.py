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
from rpo.blocks.controller.feasibility import design_check, hold_acceleration, omega_dot
from rpo.blocks.controller.guidance import WaypointTable
from rpo.blocks.controller.spec import (ATT_LAW_LOS_RATE, POS_LAW_ACC_FF, POS_LAW_PAPER, POS_LAW_SYNC_FF, SPEC,
                                        SYNC_CLOSEST)
from rpo.blocks.controller.synchronise import SyncSchedule, blended_reference, rotate_frozen
from rpo.blocks.errors import ParameterError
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
        A gain or boundary layer <= 0, a waypoint table out of order, etc.;
        a synchronised hold the thrusters or wheels cannot fly at
        ``omega_IT_T_design`` while ``sync_limit`` is 0 (required vs available
        acceleration and torque in one line).
    """

    accepts_bad_inputs = True  # NaN or unreadable inputs: flagged and coasted, never an FMI error

    spec = SPEC

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        super().__init__(params)
        p = self.params
        self.table = WaypointTable.from_params(p["wp_n"], p["wp_t"], p["wp_r_T"])
        self.alloc = ThrusterAllocator(p["thr_F_max"], p["thr_min_impulse"], p["thr_on_quantum"])
        self._I_T = np.asarray(p["I_T"], dtype=float).reshape(3, 3)
        self._I_T_inv = np.linalg.inv(self._I_T)
        self._a_avail = p["ff_fraction"] * p["thr_F_max"] / p["m_C"]
        self.feasibility = self._design_check()
        s_max = 1.0
        if self.feasibility is not None and not self.feasibility.ok:
            if p["sync_limit"] != SYNC_CLOSEST:
                raise ParameterError(f"block {SPEC.name}: {self.feasibility.message()}; lower the rate or the "
                                     f"range, or set sync_limit=1 to fly as close as the limits allow")
            s_max = self.feasibility.s_max
        sync_t = p["sync_t"] if p["sync_on"] else [-2.0, -1.0, 1e18, 2e18]  # off: held at s_max throughout
        self.sync = SyncSchedule.from_params(sync_t, s_max) if p["sync_on"] or s_max < 1.0 else None
        self._D_TR: np.ndarray | None = None
        self._last = self._zero_diagnostics()

    # -- Block contract -----------------------------------------------------
    def initialize(self, t0: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Reset and return the command for ``[t0, t0 + dt_ctrl]``."""
        self.alloc.reset()
        self._D_TR = None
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
        q_TC = self._usable_estimate(u)
        w_T = u["omega_IT_T"] if q_TC is not None else np.zeros(3)
        w_dot = omega_dot(w_T, self._I_T, self._I_T_inv)
        r_req, v_req, a_req, out = self._reference(time, hold, w_T, w_dot, q_TC is not None)
        w_C = u["omega_IC_C"]
        gyro_ok = bool(np.all(np.isfinite(w_C)))
        if q_TC is None:
            self.alloc.reset()
            F_cmd = np.zeros(3)
            T_cmd = sm.reaching_law(w_C, p["alpha_a"], p["I_C"], p["eps_a"]) if gyro_ok else np.zeros(3)
            out.update(self._last, safe_mode=True)
        else:
            D_CT = dcm(q_TC).T
            F_cmd, diag_p = self._position(u, D_CT, (r_req, v_req, a_req), w_dot)
            T_cmd, diag_a = self._attitude(u, D_CT, q_TC, w_C)
            if not gyro_ok:
                T_cmd = np.zeros(3)
                diag_a["S_a"] = self._last["S_a"]
            self._last = {**diag_p, **diag_a}
            out.update(self._last, safe_mode=not gyro_ok)
        F_thr, F_C = self.alloc.allocate(F_cmd, hold)
        out.update(F_C=F_C, F_thr=F_thr, T_C=np.clip(T_cmd, -p["T_max"], p["T_max"]))
        return out

    def _reference(self, time, hold, w_T, w_dot, usable):
        """Guidance reference in {T} (blended when synchronising) and its outputs."""
        w = self.table.reference(time)
        a_sync = hold_acceleration(w[0], w_T, w_dot)
        out = {"a_sync_req": a_sync, "sync_feasible": bool(a_sync <= self._a_avail)}
        if self.sync is None:
            r, v, a = w
            out["sync_fraction"] = 1.0
        else:
            if self._D_TR is None and usable:
                self._D_TR = np.eye(3)  # {R}: {T} frozen at the first usable estimate
            D_TR = np.eye(3) if self._D_TR is None else self._D_TR
            s = self.sync.fraction(time)
            r, v, a = blended_reference(w, s, D_TR, w_T, w_dot)
            if usable:
                self._D_TR = rotate_frozen(D_TR, w_T, hold)
            out["sync_fraction"] = s[0]
        out.update(r_req_T=r, v_req_T=v)
        return r, v, a, out

    def _design_check(self):
        """Feasibility of the hold at ``omega_IT_T_design`` (``None``: no rate given)."""
        p = self.params
        w0 = np.asarray(p["omega_IT_T_design"], dtype=float)
        if not np.any(w0):
            return None
        t, points = self.table.t, self.table.r_T
        if p["sync_on"]:  # only the waypoints held (or reached) while synchronised, even partly
            sched = SyncSchedule.from_params(p["sync_t"])
            held = [sched.fraction(t[k])[0] > 0.0 or (k + 1 < len(t) and sched.fraction(t[k + 1])[0] > 0.0)
                    for k in range(len(t))]
            if not any(held):
                return None
            points = points[np.array(held)]
        horizon = float(t[-1] - min(t[0], 0.0))
        limits = (self._a_avail, p["ff_fraction"] * float(np.min(p["T_max"])))
        return design_check(points, w0, self._I_T, horizon, limits, np.asarray(p["I_C"], dtype=float))

    def _position(self, u, D_CT, ref, w_dot):
        p = self.params
        r_req, v_req, a_req = ref
        law = p["pos_law"]
        r_e, v_e = sm.position_errors(u["r_CT_C"], u["v_TC_C"], D_CT, u["omega_IT_T"], r_req,
                                      None if law == POS_LAW_PAPER else v_req)
        S_p = v_e + p["k_p"] * r_e
        F = sm.reaching_law(S_p, p["alpha_p"], p["m_C"], p["eps_p"])
        if law == POS_LAW_ACC_FF:
            F = F + p["m_C"] * sm.reference_acceleration(D_CT, u["omega_IT_T"], r_req, v_req, a_req)
        elif law == POS_LAW_SYNC_FF:  # + the Euler term of the rotating reference
            a_ref = sm.reference_acceleration(D_CT, u["omega_IT_T"], r_req, v_req, a_req)
            F = F + p["m_C"] * (a_ref + D_CT @ sm.cross(w_dot, r_req))
        return F, {"S_p": S_p, "r_e_C": r_e}

    def _attitude(self, u, D_CT, q_TC, w_C):
        p = self.params
        # the boresight keeps on los_point_T (0: the centre of mass; + 0.0 keeps that bit-identical)
        f_T = p["los_point_T"]
        r_aim = u["r_CT_C"] + D_CT @ f_T
        v_aim = u["v_TC_C"] - D_CT @ sm.cross(u["omega_IT_T"], f_T)
        theta, q_e = sm.los_error(r_aim, R_LOS_C)
        w_ref = sm.rate_reference(D_CT, u["omega_IT_T"], r_aim, v_aim, R_LOS_C, p["att_law"] == ATT_LAW_LOS_RATE)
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
