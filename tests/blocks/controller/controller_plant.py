"""A tiny test plant for the controller's closed-loop tests (not the dynamics block).

Relative translation of the chaser about the target in {I}, linearised
gravity gradient (the Clohessy-Wiltshire field written in {I}: the target's
radial direction turns at the mean motion ``n``):
``a = -n^2 (r - 3 (e_r . r) e_r) + F_I / m``.
Chaser: rigid body, Euler's equation with the control torque.
Target: constant body rate ``omega_IT_T`` (torque-free symmetric body).
One RK4 step per call; the plant takes F_C, T_C held over the step and
exposes the dynamics block's output names.
"""

from __future__ import annotations

import numpy as np

from blocks.frames import canonical, compose, dcm, inverse, quat_rate

N_LEO = 0.0011  # rad/s, ~500 km circular orbit


class ToyPlant:
    """Chaser relative to target: translation (CW in {I}) and attitude."""

    def __init__(self, r_TC_T0, q_CT0=(0, 0, 0, 1.0), omega_IC_C0=(0, 0, 0), v_TC_T0=(0, 0, 0),
                 omega_IT_T=(0, 0, 0), m=3.59, I_C=(0.040, 0.035, 0.045), n=N_LEO):
        self.m, self.I, self.n = m, np.asarray(I_C, float), n
        self.w_T = np.asarray(omega_IT_T, float)
        q_TI = np.array([0.0, 0.0, 0.0, 1.0])  # {T} = {I} at t0
        D_IT = dcm(q_TI).T
        r_I = D_IT @ np.asarray(r_TC_T0, float)
        v_I = D_IT @ (np.asarray(v_TC_T0, float) + np.cross(self.w_T, r_TC_T0))
        q_CI = compose(q_CT0, q_TI)
        self.x = np.concatenate([r_I, v_I, q_CI, omega_IC_C0, q_TI])
        self.t = 0.0

    def _f(self, t, x, F_C, T_C):
        r, v, q_CI, w, q_TI = x[0:3], x[3:6], x[6:10], x[10:13], x[13:17]
        e_r = np.array([np.cos(self.n * t), np.sin(self.n * t), 0.0])
        a = -self.n**2 * (r - 3.0 * (e_r @ r) * e_r) + dcm(q_CI).T @ F_C / self.m
        dw = (T_C - np.cross(w, self.I * w)) / self.I
        return np.concatenate([v, a, quat_rate(q_CI, w), dw, quat_rate(q_TI, self.w_T)])

    def step(self, dt, F_C, T_C):
        t, x = self.t, self.x
        k1 = self._f(t, x, F_C, T_C)
        k2 = self._f(t + dt / 2, x + dt / 2 * k1, F_C, T_C)
        k3 = self._f(t + dt / 2, x + dt / 2 * k2, F_C, T_C)
        k4 = self._f(t + dt, x + dt * k3, F_C, T_C)
        self.x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.x[6:10] = canonical(self.x[6:10])
        self.x[13:17] = canonical(self.x[13:17])
        self.t = t + dt

    def outputs(self):
        r, v, q_CI, w, q_TI = self.x[0:3], self.x[3:6], self.x[6:10], self.x[10:13], self.x[13:17]
        D_CI = dcm(q_CI)
        q_TC = compose(q_TI, inverse(q_CI))
        return {"r_CT_C": -D_CI @ r, "v_TC_C": D_CI @ v, "q_TC": q_TC, "omega_IT_T": self.w_T.copy(),
                "omega_IC_C": w.copy(), "est_valid": True, "r_TC_T": dcm(q_TI) @ r}


def run_loop(ctrl, plant, t_end, dt=0.1, corrupt=None):
    """Truth feedback loop (Gauss-Seidel order: plant, then controller).

    Returns a dict of stacked arrays: ``t`` and every output of both sides.
    ``corrupt(t, u) -> u`` may alter the controller's inputs (fault tests).
    """
    u = plant.outputs()
    y = ctrl.initialize(0.0, u)
    rec = {k: [v] for k, v in {**u, **y}.items()}
    rec["t"] = [0.0]
    n = int(round(t_end / dt))
    for i in range(n):
        plant.step(dt, y["F_C"], y["T_C"])
        u = plant.outputs()
        if corrupt is not None:
            u = corrupt((i + 1) * dt, u)
        y = ctrl.step(i * dt, dt, u)
        for k, v in {**u, **y}.items():
            rec[k].append(v)
        rec["t"].append((i + 1) * dt)
    return {k: np.array(v) for k, v in rec.items()}
