"""Finite-difference linearisation of an FMU, through the FMI interface only.

For control design on the exported model itself (not its Python block): the
discrete map ``x1 = Phi x0 + Gamma u`` over one step ``dt`` of an FMU whose
initial state is set by parameters, e.g. the dynamics FMU about station
keeping, compared with the analytic Clohessy-Wiltshire matrices in
``tests/systems/test_linearize.py`` and ``docs/control-design.md``. Each
column is a central difference of two one-step runs of the FMU in the
project's master (an FMU without ``fmi2GetFMUstate`` can be linearised too).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.structure import SystemStructure


def one_step(fmu: Path, params: dict, dt: float, outputs: Sequence[str]) -> np.ndarray:
    """Outputs (vector base names, concatenated) of ``fmu`` after one step of ``dt``."""
    s = SystemStructure("linearize", base_step=dt)
    s.add("m", fmu, dt, **params)
    row = simulate_system(s, RunOptions(stop_time=dt, record=[f"m.{name}" for name in outputs])).samples[-1]
    return np.array([row[c] for c in row.dtype.names[1:]], dtype=float)


def _vector_params(name: str, values: np.ndarray) -> dict:
    return {f"{name}[{i + 1}]": float(v) for i, v in enumerate(values)}


def linearize_fmu(fmu: str | Path, params: dict, states: Sequence[tuple[str, int, float]],
                  inputs: Sequence[tuple[str, int, float]], outputs: Sequence[str], x0: np.ndarray,
                  dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete map of ``fmu`` about ``x0`` with zero inputs.

    Parameters
    ----------
    fmu : path
        The ``.fmu`` file.
    params : dict
        Fixed parameters of the run (FMI names).
    states : sequence of (parameter base name, size, perturbation)
        The parameters that set the initial state, in the order of ``x0``,
        e.g. ``[("r_TC_H0", 3, 0.1), ("v_TC_H0", 3, 1e-3)]``.
    inputs : sequence of (input base name, size, perturbation)
        Inputs held over the step, e.g. ``[("F_C", 3, 1e-3)]``.
    outputs : sequence of str
        Output base names giving the state after the step, same order as
        ``x0`` (``["r_TC_H", "v_TC_H"]``).
    x0 : ndarray
        Linearisation point.
    dt : float
        Step of the map [s].

    Returns
    -------
    Phi : (n, n) ndarray
    Gamma : (n, m) ndarray
    """
    x0 = np.asarray(x0, dtype=float)
    cuts = np.cumsum([0] + [size for _, size, _ in states])
    n_u = sum(size for _, size, _ in inputs)

    def run(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        p = dict(params)
        for (name, _, _), a, b in zip(states, cuts[:-1], cuts[1:]):
            p.update(_vector_params(name, x[a:b]))
        k = 0
        for name, size, _ in inputs:
            p.update(_vector_params(name, u[k:k + size]))
            k += size
        return one_step(Path(fmu), p, dt, outputs)

    steps_x = np.concatenate([np.full(size, h) for _, size, h in states])
    steps_u = np.concatenate([np.full(size, h) for _, size, h in inputs]) if inputs else np.zeros(0)
    Phi, Gamma = np.zeros((x0.size, x0.size)), np.zeros((x0.size, n_u))
    for j, h in enumerate(steps_x):
        dx = np.zeros(x0.size)
        dx[j] = h
        Phi[:, j] = (run(x0 + dx, np.zeros(n_u)) - run(x0 - dx, np.zeros(n_u))) / (2 * h)
    for j, h in enumerate(steps_u):
        du = np.zeros(n_u)
        du[j] = h
        Gamma[:, j] = (run(x0, du) - run(x0, -du)) / (2 * h)
    return Phi, Gamma
