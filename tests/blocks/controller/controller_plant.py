"""Truth-feedback loop of the controller's closed-loop tests.

The plant is the project's :class:`~rpo.blocks.dynamics.DynamicsBlock` (two-body
orbits of target and chaser, rigid-body attitude, wheels, thrusters); the
controller receives its *true* outputs, the wiring the systems use for design
work (dynamics -> controller, no estimator).
"""

from __future__ import annotations

import numpy as np

from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.frames import dcm


class DynamicsPlant:
    """Step-by-step wrapper of DynamicsBlock with the chaser position in {T} added."""

    def __init__(self, r_TC_H0, q_CT0=(0, 0, 0, 1.0), omega_IC_C0=(0, 0, 0), **params):
        params = {"r_TC_H0": list(r_TC_H0), "q_CT0": list(q_CT0), "omega_IC_C0": list(omega_IC_C0), **params}
        self.block = DynamicsBlock(params)
        self.t = 0.0
        self.y = self.block.initialize(0.0, {"F_C": np.zeros(3), "T_C": np.zeros(3)})

    def step(self, dt, F_C, T_C):
        self.y = self.block.step(self.t, dt, {"F_C": F_C, "T_C": T_C})
        self.t += dt

    def outputs(self):
        y = self.y
        return {**y, "est_valid": True, "r_TC_T": dcm(y["q_TC"]) @ (-y["r_CT_C"])}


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
