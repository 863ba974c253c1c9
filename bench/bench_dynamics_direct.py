"""Dynamics block called directly in Python: µs per 0.1 s step, and its accuracy.

Prints
1. the block's cost per ``step`` over 1200 s at 0.1 s (the closed-loop run),
   best of 3, and the baseline measured in the same process: the same
   right-hand side integrated by ``scipy.integrate.solve_ivp`` restarted
   every 0.1 s step (what a block built on solve_ivp would cost);
2. the integrator error over one orbit at the default 0.1 s step against
   DOP853 at rtol 1e-12 (same equations, J2 on, tumbling target, spinning
   chaser with wheel torque and thrust).

Run: ``.venv/bin/python bench/bench_dynamics_direct.py``
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from rpo.blocks import frames
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.constants import MU, R_E
from rpo.blocks.dynamics.propagator import derivative

DT = 0.1
T_RUN = 1200.0
TUMBLE = {"omega_IT_T0": [0.02, -0.05, 0.03], "omega_IC_C0": [0.01, 0.0, -0.02], "j2_on": True,
          "I_T": [1300.0, 40.0, -25.0, 40.0, 1700.0, 60.0, -25.0, 60.0, 2000.0]}
# held inputs: small enough that no limit is reached in one orbit (DOP853 sees no saturation)
U = {"F_C": np.array([1e-3, -5e-4, 2e-4]), "T_C": np.array([1e-6, -1e-6, 5e-7])}


def time_block(params: dict, n_steps: int) -> float:
    """Seconds per step of ``DynamicsBlock.step`` (inputs as numpy arrays, as the FMU passes them)."""
    b = DynamicsBlock(params)
    b.initialize(0.0, U)
    t0 = time.perf_counter()
    for k in range(n_steps):
        b.step(k * DT, DT, U)
    return (time.perf_counter() - t0) / n_steps


def time_solve_ivp(params: dict, n_steps: int, method: str) -> float:
    """Seconds per 0.1 s step when each step is one ``solve_ivp`` call (restarted: new inputs)."""
    b = DynamicsBlock(params)
    b.initialize(0.0, U)
    F, tau = tuple(U["F_C"].tolist()), tuple(U["T_C"].tolist())
    f = lambda t, y: np.array(derivative(tuple(y.tolist()), b.model, F, tau))  # noqa: E731
    y = np.array(b.x)
    t0 = time.perf_counter()
    for k in range(n_steps):
        y = solve_ivp(f, (k * DT, (k + 1) * DT), y, method=method, rtol=1e-10, atol=1e-10).y[:, -1]
    return (time.perf_counter() - t0) / n_steps


def orbit_error(params: dict) -> dict[str, float]:
    """RK4 at 0.1 s vs DOP853 (rtol 1e-12) over one orbit, inputs held constant."""
    b = DynamicsBlock(params)
    b.initialize(0.0, U)
    F, tau = tuple(U["F_C"].tolist()), tuple(U["T_C"].tolist())
    a = R_E + b.params["altitude_m"]
    period = 2 * math.pi * math.sqrt(a**3 / MU)
    n = int(round(period / DT))
    f = lambda t, y: np.array(derivative(tuple(y.tolist()), b.model, F, tau))  # noqa: E731
    ref = solve_ivp(f, (0.0, n * DT), np.array(b.x), method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    for k in range(n):
        b.step(k * DT, DT, U)
    x = np.array(b.x)
    return {
        "orbit period [s]": n * DT,
        "target position |dr| [m]": float(np.linalg.norm(x[0:3] - ref[0:3])),
        "target velocity |dv| [m/s]": float(np.linalg.norm(x[3:6] - ref[3:6])),
        "relative position |d(r_C - r_T)| [m]": float(np.linalg.norm(x[6:9] - ref[6:9])),
        "relative velocity [m/s]": float(np.linalg.norm(x[9:12] - ref[9:12])),
        "target attitude [rad]": frames.angle_between(x[12:16], ref[12:16] / np.linalg.norm(ref[12:16])),
        "target rate [rad/s]": float(np.linalg.norm(x[16:19] - ref[16:19])),
        "chaser attitude [rad]": frames.angle_between(x[19:23], ref[19:23] / np.linalg.norm(ref[19:23])),
        "chaser rate [rad/s]": float(np.linalg.norm(x[23:26] - ref[23:26])),
        "wheel momentum [N m s]": float(np.linalg.norm(x[26:29] - ref[26:29])),
    }


def main() -> None:
    n = int(round(T_RUN / DT))
    per_step = min(time_block(TUMBLE, n) for _ in range(3))
    print(f"DynamicsBlock.step, {T_RUN:.0f} s at {DT} s ({n} steps): {per_step * 1e6:.1f} us/step, "
          f"{per_step * n:.2f} s per run (best of 3)")
    for method in ("RK45", "DOP853"):
        base = time_solve_ivp(TUMBLE, 300, method)
        print(f"baseline solve_ivp({method}, rtol 1e-10) restarted per step: {base * 1e6:.0f} us/step "
              f"-> block is {base / per_step:.1f}x faster")
    print("RK4 at 0.1 s vs DOP853 rtol 1e-12 over one orbit (J2 on, tumbling, thrust and torque held):")
    for k, v in orbit_error(TUMBLE).items():
        print(f"  {k:40s} {v:.3e}")


if __name__ == "__main__":
    main()
