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
from pathlib import Path
from types import ModuleType
from typing import Any, Mapping

import numpy as np

from rpo.blocks.controller import sliding_mode as sm
from rpo.blocks.controller.allocation import ThrusterAllocator, _clip
from rpo.blocks.controller.feasibility import design_check
from rpo.blocks.controller.guidance import WaypointTable
from rpo.blocks.controller.spec import ATT_LAW_LOS_RATE, SPEC, SYNC_CLOSEST
from rpo.blocks.controller.synchronise import SyncSchedule, blended_reference, rotate_frozen
from rpo.blocks.errors import ParameterError
from rpo.blocks.jit import load_kernels
from rpo.blocks.ports import Block, FlatOutputs, coerce
from rpo.blocks.scene.rig import R_LOS_C

_ZERO3 = np.zeros(3)


def kernels() -> ModuleType:
    """The compiled law (:mod:`rpo.blocks.controller.kernels`), loaded once per process."""
    return load_kernels(Path(__file__).with_name("kernels.py"), "rpo_controller_kernels")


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
        self._k = kernels()
        k = self._k
        prm = np.zeros(k.N_PRM)
        for i, name in ((k.K_P, "k_p"), (k.ALPHA_P, "alpha_p"), (k.EPS_P, "eps_p"), (k.M_C, "m_C"),
                        (k.K_A1, "k_a1"), (k.K_A2, "k_a2"), (k.ALPHA_A, "alpha_a"), (k.EPS_A, "eps_a")):
            prm[i] = p[name]
        prm[k.POS_LAW], prm[k.LOS_RATE] = p["pos_law"], float(p["att_law"] == ATT_LAW_LOS_RATE)
        self._prm = prm
        self._I_C = np.asarray(p["I_C"], dtype=float).copy()
        self._f_T = np.asarray(p["los_point_T"], dtype=float).copy()
        self._L = np.asarray(R_LOS_C, dtype=float).copy()
        self._T_min = -p["T_max"]
        self._T_max = p["T_max"]
        # what never changes in a run, in step_law's layout; the reference is fixed in {T} and
        # the thrust ideal unless synchronising or quantising (those take the Python path)
        self._cst = np.concatenate((self._I_C, self._f_T, self._L, self._I_T.reshape(9),
                                    self._I_T_inv.reshape(9), [self.alloc.F_max], self._T_max))
        self._fixed_ref = self.sync is None and not self.alloc.quantised
        self._tab = self.table.rows()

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

        Float64 vectors of the right shape (what the FMU wrapper hands over) are
        taken as they are, not copied: the block keeps no reference to its inputs.

        Raises
        ------
        PortError
            Only for a wrong size or type (a wiring error, not a value).
        """
        get = u.get
        r, v, q, w, g = get("r_CT_C"), get("v_TC_C"), get("q_TC"), get("omega_IT_T"), get("omega_IC_C")
        # one tuple comparison each for the types, shapes and dtypes: the per-port loop cost ~5 us
        if (type(r), type(v), type(q), type(w), type(g)) != _ARRAYS \
                or (r.shape, v.shape, q.shape, w.shape, g.shape) != _SHAPES \
                or (r.dtype, v.dtype, q.dtype, w.dtype, g.dtype) != _DTYPES:
            return {p.name: coerce(p, u[p.name], check_finite=False) if p.name in u else p.default_value()
                    for p in cls.spec.inputs}
        valid = bool(u["est_valid"]) if "est_valid" in u else _EST_VALID_DEFAULT
        return {"r_CT_C": r, "v_TC_C": v, "q_TC": q, "omega_IT_T": w, "est_valid": valid, "omega_IC_C": g}

    # -- the control law ----------------------------------------------------
    def control(self, time: float, hold: float, u: Mapping[str, Any]) -> FlatOutputs:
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
        FlatOutputs
            Every output port of the spec; the real ones are views of one array
            (``kernels.control_law``'s layout), so the output check and the FMU
            read it once.
        """
        k = self._k
        y = np.empty(k.N_OUT)  # every real output, in the spec's order, then the commands F, T
        if self._fixed_ref:  # no synchronisation, ideal thrusters: the step in one compiled call
            y[k.SYNC_FRACTION] = 1.0
            done = k.step_law(bool(u["est_valid"]), u["r_CT_C"], u["v_TC_C"], u["q_TC"], u["omega_IT_T"],
                              u["omega_IC_C"], self._tab, self.table.segment(time), self._prm, self._cst,
                              self._last, y)
            if done == k.STEP_UNUSABLE:
                self._coast(hold, u["omega_IC_C"], y)
            safe = done != k.STEP_DONE
        else:
            safe = self._control_python(time, hold, u, y)
        out = FlatOutputs(F_C=y[0:3], T_C=y[3:6], theta_LOS=float(y[6]), S_p=y[7:10], S_a=y[10:13],
                          r_e_C=y[13:16], r_req_T=y[16:19], v_req_T=y[19:22], F_thr=y[22:28],
                          safe_mode=safe, sync_fraction=float(y[28]), a_sync_req=float(y[29]),
                          sync_feasible=bool(y[29] <= self._a_avail))
        out.flat = y[:k.N_REAL]
        return out

    def _control_python(self, time: float, hold: float, u: Mapping[str, Any], y: np.ndarray) -> bool:
        """The step in Python calls around :func:`kernels.control_law` (synchronised or
        quantised; the reference :func:`kernels.step_law` is tested against); writes ``y``,
        returns ``safe_mode``."""
        k = self._k
        q_TC = np.empty(4)
        usable = k.usable(bool(u["est_valid"]), u["r_CT_C"], u["v_TC_C"], u["q_TC"], u["omega_IT_T"], q_TC)
        w_T = u["omega_IT_T"] if usable else _ZERO3
        w_dot = np.empty(3)
        k.omega_dot(w_T, self._cst[k.C_I_T:k.C_I_T + 9], self._cst[k.C_I_T_INV:k.C_I_T_INV + 9], w_dot)  # flat
        ref = self._reference(time, hold, w_T, w_dot, usable, y)
        w_C = u["omega_IC_C"]
        if not usable:
            self._coast(hold, w_C, y)
            return True
        # the law in one compiled call, the same bits as sliding_mode's numpy (kernels.py)
        k.control_law(np.concatenate((u["r_CT_C"], u["v_TC_C"], u["omega_IT_T"], w_C, q_TC)),
                      ref, self._prm, self._I_C, self._f_T, self._L, w_dot, y)
        gyro_ok = math.isfinite(w_C[0]) and math.isfinite(w_C[1]) and math.isfinite(w_C[2])
        if not gyro_ok:
            y[k.S_A:k.S_A + 3] = self._last[k.S_A - k.THETA:k.S_A - k.THETA + 3]
            y[k.T:k.T + 3] = 0.0
        self._last = y[k.THETA:k.R_E + 3].copy()
        self._allocate(hold, y)
        return not gyro_ok

    def _coast(self, hold: float, w_C: np.ndarray, y: np.ndarray) -> None:
        """Safe mode into ``y``: no thrust, gyro rate damping, the diagnostics held."""
        k, p = self._k, self.params
        gyro_ok = math.isfinite(w_C[0]) and math.isfinite(w_C[1]) and math.isfinite(w_C[2])
        self.alloc.reset()
        y[k.F:k.F + 3] = 0.0
        y[k.T:k.T + 3] = sm.reaching_law(w_C, p["alpha_a"], p["I_C"], p["eps_a"]) if gyro_ok else 0.0
        y[k.THETA:k.R_E + 3] = self._last  # theta_LOS, S_p, S_a, r_e_C hold their last valid values
        self._allocate(hold, y)

    def _allocate(self, hold: float, y: np.ndarray) -> None:
        k = self._k
        self.alloc.allocate_into(y[k.F:k.F + 3], hold, y[k.F_THR:k.F_THR + 6], y[k.F_C:k.F_C + 3])
        _clip(y[k.T:k.T + 3], self._T_min, self._T_max, out=y[k.T_C:k.T_C + 3])

    def _reference(self, time, hold, w_T, w_dot, usable, y):
        """Guidance reference in {T} (blended when synchronising), rows r, v, a.

        Writes ``r_req_T``, ``v_req_T``, ``sync_fraction`` and ``a_sync_req`` into ``y``.
        """
        k = self._k
        w = self.table.reference(time)
        y[k.A_SYNC] = k.hold_acceleration(w[0], w_T, w_dot)
        if self.sync is None:
            ref = np.array(w)
            y[k.SYNC_FRACTION] = 1.0
        else:
            if self._D_TR is None and usable:
                self._D_TR = np.eye(3)  # {R}: {T} frozen at the first usable estimate
            D_TR = np.eye(3) if self._D_TR is None else self._D_TR
            s = self.sync.fraction(time)
            ref = np.array(blended_reference(w, s, D_TR, w_T, w_dot))
            if usable:
                self._D_TR = rotate_frozen(D_TR, w_T, hold)
            y[k.SYNC_FRACTION] = s[0]
        y[k.R_REQ:k.V_REQ + 3] = ref[0:2].reshape(6)
        return ref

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

    @staticmethod
    def _zero_diagnostics() -> np.ndarray:
        # theta_LOS, S_p, S_a, r_e_C as they lie in the output array (kernels' layout)
        return np.zeros(10)


# the vector inputs as accept_inputs takes them without copies (the FMU wrapper's form)
_VECTORS = ("r_CT_C", "v_TC_C", "q_TC", "omega_IT_T", "omega_IC_C")
_ARRAYS = (np.ndarray,) * len(_VECTORS)
_SHAPES = tuple((SPEC.port(name).size,) for name in _VECTORS)
_DTYPES = (np.dtype(np.float64),) * len(_VECTORS)
_EST_VALID_DEFAULT = bool(SPEC.port("est_valid").default_value())
