"""Nonlinear counterparts of ``design.py``: the dynamics block itself.

* :func:`linearize_dynamics` - finite-difference linearisation of
  :class:`~rpo.blocks.dynamics.DynamicsBlock` (two-body orbits of both
  spacecraft) about station keeping, as the discrete map over one step;
  compared with the analytic CW matrices in the tests and the docs.
* :func:`simulate_offset` - the truth closed loop (DynamicsBlock +
  ControllerBlock at 0.1 s) from a small offset, for comparing the settling
  time the linear design predicts with the simulated one.

The target holds the Hill attitude here (``omega_IT_T = n Z_T``, {T} = {H}),
so the reference point is a CW equilibrium and the design model is exact up
to the orbit's nonlinearity; the scenario's inertially fixed target adds a
slowly turning gravity-gradient force (3 n^2 x 18 m ~ 6.5e-5 m/s^2).
"""

from __future__ import annotations

import numpy as np

from rpo.blocks.controller.block import ControllerBlock
from rpo.blocks.controller.design import N_DESIGN, settling_time
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.frames import angle_between, dcm

STATION = np.array([0.0, 18.0, 0.0])


def _hill_fixed(n: float) -> dict:
    """Dynamics parameters for a target (and chaser) turning with {H}."""
    return {"omega_IT_T0": [0.0, 0.0, n], "omega_IC_C0": [0.0, 0.0, n], "gyro_sigma": 0.0,
            "gyro_bias_C": [0.0, 0.0, 0.0]}


def propagate(x0: np.ndarray, F_H: np.ndarray, dt: float, n: float) -> np.ndarray:
    """State ``[r_TC_H, v_TC_H]`` after one DynamicsBlock step of ``dt``.

    Parameters
    ----------
    x0 : (6,) ndarray
        Initial position [m] and Hill-frame velocity [m/s] in {H}.
    F_H : (3,) ndarray
        Force held over the step [N]; {C} = {H} at t0 and turns with it.
    dt : float
        Step [s].
    n : float
        Mean motion of the default orbit [rad/s].
    """
    block = DynamicsBlock({**_hill_fixed(n), "r_TC_H0": list(x0[:3]), "v_TC_H0": list(x0[3:]),
                           "thrust_max": [1.0, 1.0, 1.0]})
    block.initialize(0.0, {"F_C": np.zeros(3), "T_C": np.zeros(3)})
    y = block.step(0.0, dt, {"F_C": np.asarray(F_H, float), "T_C": np.zeros(3)})
    return np.concatenate([y["r_TC_H"], y["v_TC_H"]])


def linearize_dynamics(dt: float = 10.0, h_r: float = 0.1, h_v: float = 1e-3, h_F: float = 1e-3):
    """Discrete map ``x1 = Phi x0 + Gamma F`` of the dynamics block at station keeping.

    Central differences about ``x0 = [0, 18, 0, 0, 0, 0]`` (a CW
    equilibrium), ``F = 0``.

    Parameters
    ----------
    dt : float
        Step of the map [s].
    h_r, h_v, h_F : float
        Perturbations of position [m], velocity [m/s] and force [N]; the
        motion is linear to ~1e-7 over them (gravity varies on 7000 km).

    Returns
    -------
    Phi : (6, 6) ndarray
    Gamma : (6, 3) ndarray
    """
    n = N_DESIGN
    x0 = np.concatenate([STATION, np.zeros(3)])
    Phi, Gamma = np.zeros((6, 6)), np.zeros((6, 3))
    for j, h in enumerate([h_r] * 3 + [h_v] * 3):
        dx = np.zeros(6)
        dx[j] = h
        Phi[:, j] = (propagate(x0 + dx, np.zeros(3), dt, n) - propagate(x0 - dx, np.zeros(3), dt, n)) / (2 * h)
    for j in range(3):
        dF = np.zeros(3)
        dF[j] = h_F
        Gamma[:, j] = (propagate(x0, dF, dt, n) - propagate(x0, -dF, dt, n)) / (2 * h_F)
    return Phi, Gamma


def simulate_offset(params: dict, which: str, offset: float | None = None, t_end: float | None = None,
                    dt: float = 0.1) -> dict:
    """Truth closed loop from a small offset; returns ``t``, ``err``, ``settling_s``.

    Parameters
    ----------
    params : dict
        ControllerBlock parameters.
    which : {"position", "attitude"}
        ``position``: chaser ``offset`` m (default 0.5) off its reference
        along Z (orbit normal), ``err`` = that error [m]. ``attitude``: chaser
        turned ``offset`` rad (default 0.02) about X_C, ``err`` = the LOS
        angle [rad].
    """
    n = N_DESIGN
    dyn = dict(_hill_fixed(n))
    if which == "position":
        offset, t_end = offset or 0.5, t_end or 200.0
        dyn["r_TC_H0"] = [0.0, 18.0, offset]
    else:
        offset, t_end = offset or 0.02, t_end or 60.0
        dyn["q_CT0"] = [float(np.sin(offset / 2)), 0.0, 0.0, float(np.cos(offset / 2))]
    ctrl = ControllerBlock({**params, "wp_n": 1, "wp_r_T": list(STATION) * 8})
    plant = DynamicsBlock(dyn)
    y = plant.initialize(0.0, {"F_C": np.zeros(3), "T_C": np.zeros(3)})
    c = ctrl.initialize(0.0, y)
    ts, errs = [0.0], []
    for i in range(int(round(t_end / dt)) + 1):
        if i:
            y = plant.step((i - 1) * dt, dt, {"F_C": c["F_C"], "T_C": c["T_C"]})
            c = ctrl.step((i - 1) * dt, dt, y)
            ts.append(i * dt)
        if which == "position":
            errs.append((dcm(y["q_TC"]) @ -y["r_CT_C"] - STATION)[2])
        else:
            errs.append(c["theta_LOS"])
    t, err = np.array(ts), np.array(errs)
    return {"t": t, "err": err, "settling_s": settling_time(t, err),
            "final_attitude_error_rad": angle_between(y["q_TC"], [0, 0, 0, 1.0])}
