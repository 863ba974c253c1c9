"""Finite-difference linearisation of an FMU, through the FMI interface only.

For control design on the exported model itself (not its Python block): the
discrete map ``x1 = Phi x0 + Gamma u`` over one step ``dt`` of an FMU whose
initial state is set by parameters, e.g. the dynamics FMU about station
keeping (:data:`STATION_KEEPING`), compared with the analytic
Clohessy-Wiltshire matrices in ``tests/systems/test_linearize.py`` and
``docs/control-design.md``. Each column is a central difference of two
one-step runs of the FMU in the project's master (an FMU without
``fmi2GetFMUstate`` can be linearised too).

The parameters that fix the operating point must be passed explicitly, not
left to the FMU's defaults: a default that differs from the design point
gives a model that is quietly wrong. The dynamics FMU's chaser left at its
default rate 0 (inertially fixed) turns against {H} by ``n dt`` = 0.011 rad
over a 10 s step, and the in-plane cross terms of ``Gamma`` (force along Y to
position along X, 0.103 m/N) come out 50 % too large. So
:func:`linearize_fmu` refuses, naming the missing parameter.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from rpo.systems.errors import OperatingPointError
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.structure import SystemStructure, variables, vector_elements

#: Parameters an FMU's linearisation always needs, by ``modelName``. The
#: dynamics FMU: the orbit (mean motion, circular, no J2: the CW assumptions)
#: and the chaser's rate, since ``F_C`` is in {C} and the CW input matrix
#: holds only while {C} turns with {H}.
NEEDS = {"RpoDynamics": ("altitude_m", "ecc", "j2_on", "omega_IC_C0")}


@dataclass(frozen=True)
class OperatingPoint:
    """What :func:`linearize_fmu` perturbs about, and what it needs given.

    Attributes
    ----------
    states : tuple of (parameter base name, size, perturbation)
        The parameters that set the initial state, in the order of ``x0``,
        e.g. ``(("r_TC_H0", 3, 0.1), ("v_TC_H0", 3, 1e-3))``.
    inputs : tuple of (input base name, size, perturbation)
        Inputs held over the step, e.g. ``(("F_C", 3, 1e-3),)``.
    outputs : tuple of str
        Output base names giving the state after the step, same order as
        ``x0`` (``("r_TC_H", "v_TC_H")``).
    x0 : tuple of float
        Linearisation point.
    dt : float
        Step of the map [s].
    requires : tuple of str
        Parameters (base names) that must be in ``params``, besides the FMU's
        own :data:`NEEDS`.
    """

    states: tuple
    inputs: tuple
    outputs: tuple
    x0: tuple
    dt: float
    requires: tuple = ()


#: The dynamics FMU at the station-keeping point ``r_TC_H = [0, 18, 0]`` m at
#: rest in {H}, thrust ``F_C`` held over a 10 s step: the discrete CW map.
STATION_KEEPING = OperatingPoint(states=(("r_TC_H0", 3, 0.1), ("v_TC_H0", 3, 1e-3)), inputs=(("F_C", 3, 1e-3),),
                                 outputs=("r_TC_H", "v_TC_H"), x0=(0.0, 18.0, 0.0, 0.0, 0.0, 0.0), dt=10.0)


def one_step(fmu: Path, params: dict, dt: float, outputs) -> np.ndarray:
    """Outputs (vector base names, concatenated) of ``fmu`` after one step of ``dt``."""
    s = SystemStructure("linearize", base_step=dt)
    s.add("m", fmu, dt, **params)
    row = simulate_system(s, RunOptions(stop_time=dt, record=[f"m.{name}" for name in outputs])).samples[-1]
    return np.array([row[c] for c in row.dtype.names[1:]], dtype=float)


def _vector_params(name: str, values) -> dict:
    return {f"{name}[{i + 1}]": float(v) for i, v in enumerate(values)}


def flat_params(params: dict) -> dict:
    """``params`` with list or array values spread over ``name[1]``, ``name[2]``..."""
    out = {}
    for name, value in params.items():
        out.update(_vector_params(name, value) if np.ndim(value) == 1 else {name: value})
    return out


def missing_parameters(fmu_names: dict, params: dict, required) -> list[str]:
    """Problems with ``required`` base names in ``params`` (flat FMI names); empty when all given.

    Parameters
    ----------
    fmu_names : dict
        The FMU's variable names (any values).
    params : dict
        Flat FMI parameter names (``"omega_IC_C0[3]"``) to values.
    required : iterable of str
        Scalar or vector base names.

    Returns
    -------
    list of str
        One line per missing or unknown name, e.g. ``"omega_IC_C0[1..3] not given"``.
    """
    problems = []
    for name in dict.fromkeys(required):  # keep order, drop repeats
        elements = [name] if name in fmu_names else vector_elements(fmu_names, name)
        if not elements:
            problems.append(f"{name}: no such variable in the FMU")
        elif any(e not in params for e in elements):
            shown = name if elements == [name] else f"{name}[1..{len(elements)}]"
            problems.append(f"{shown} not given")
    return problems


def check_operating_point(fmu: str | Path, params: dict, point: OperatingPoint) -> None:
    """Raise :class:`OperatingPointError` unless ``params`` fixes the operating point.

    Parameters
    ----------
    fmu : path
        The ``.fmu`` file.
    params : dict
        Parameters of the run, flat FMI names.
    point : OperatingPoint
        Its ``requires``, the FMU's :data:`NEEDS`; its state and input names
        must exist in the FMU.
    """
    fmu = Path(fmu)
    names = variables(fmu)
    required = NEEDS.get(read_model_description(str(fmu)).modelName, ()) + tuple(point.requires)
    problems = missing_parameters(names, params, required)
    problems += [f"{name}: no such variable in the FMU" for name, _, _ in point.states + point.inputs
                 if name not in names and not vector_elements(names, name)]
    if problems:
        raise OperatingPointError([p + (" (an FMU default need not be the operating point)"
                                        if p.endswith("not given") else "") for p in problems],
                                  f"linearize {fmu.name}")


def linearize_fmu(fmu: str | Path, params: dict,
                  point: OperatingPoint = STATION_KEEPING) -> tuple[np.ndarray, np.ndarray]:
    """Discrete map of ``fmu`` about ``point.x0`` with zero inputs.

    Parameters
    ----------
    fmu : path
        The ``.fmu`` file.
    params : dict
        Fixed parameters of the run (FMI names; a list value sets a vector's
        elements). Must hold ``point.requires`` and the FMU's :data:`NEEDS`.
    point : OperatingPoint
        What to perturb, by how much, and the step (default
        :data:`STATION_KEEPING`).

    Returns
    -------
    Phi : (n, n) ndarray
    Gamma : (n, m) ndarray

    Raises
    ------
    OperatingPointError
        A parameter the operating point needs is not in ``params``, or a
        state or input name is not in the FMU; checked before any run.
    """
    params = flat_params(params)
    check_operating_point(fmu, params, point)
    x0 = np.asarray(point.x0, dtype=float)
    cuts = np.cumsum([0] + [size for _, size, _ in point.states])
    n_u = sum(size for _, size, _ in point.inputs)

    def run(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        p = dict(params)
        for (name, _, _), a, b in zip(point.states, cuts[:-1], cuts[1:]):
            p.update(_vector_params(name, x[a:b]))
        k = 0
        for name, size, _ in point.inputs:
            p.update(_vector_params(name, u[k:k + size]))
            k += size
        return one_step(Path(fmu), p, point.dt, point.outputs)

    steps_x = np.concatenate([np.full(size, h) for _, size, h in point.states])
    steps_u = np.concatenate([np.full(size, h) for _, size, h in point.inputs]) if point.inputs else np.zeros(0)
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
