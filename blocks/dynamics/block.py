"""The orbital and attitude dynamics block (paper §3, Fig. 9).

Truth model of the closed loop: target and chaser about the Earth, their
attitudes, the chaser's wheels and thrusters, its gyro, the Sun direction.
See ``docs/blocks/dynamics.md`` for the equations and measured accuracy.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import ModuleType
from typing import Any, Mapping

import numpy as np

from rpo.blocks import frames
from rpo.blocks.constants import J2, MU, R_E
from rpo.blocks.dynamics.actuators import saturate_force, scale_force, wheel_torque
from rpo.blocks.dynamics.attitude import inertia_problems, inertia_tuples
from rpo.blocks.dynamics.orbit import elements_to_inertial, hill_frame, hill_to_inertial, j2_acceleration
from rpo.blocks.dynamics.propagator import ZERO3, Model
from rpo.blocks.rotation_kernels import canonical, compose_inv, dcm_rows, mat_vec, quat_from_rows
from rpo.blocks.dynamics.sensors import Gyro
from rpo.blocks.dynamics.spec import SPEC
from rpo.blocks.errors import ParameterError, PortError
from rpo.blocks.jit import load_kernels
from rpo.blocks.ports import Block, FlatOutputs


def kernels() -> ModuleType:
    """The compiled RK4 step (:mod:`rpo.blocks.dynamics.kernels`), loaded once per process."""
    return load_kernels(Path(__file__).with_name("kernels.py"), "rpo_dynamics_kernels")


class DynamicsBlock(Block):
    """Target and chaser translational and rotational motion in {I}.

    Parameters
    ----------
    params : mapping, optional
        Values for the parameters of :data:`rpo.blocks.dynamics.spec.SPEC`
        (defaults otherwise).

    Raises
    ------
    ParameterError
        Any parameter out of range: non-positive mass, an inertia that is not
        symmetric positive definite, a perigee below the Earth's surface, a
        zero quaternion or Sun vector, wheels started beyond their limit.
        All problems are listed in one message.
    """

    spec = SPEC

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        super().__init__(params)
        p = self.params
        problems = inertia_problems("I_T", p["I_T"]) + inertia_problems("I_C", p["I_C"])
        a = R_E + p["altitude_m"]
        if a * (1.0 - p["ecc"]) <= R_E:
            problems.append(f"perigee radius a(1 - ecc) = {a * (1.0 - p['ecc']):.1f} m is inside the Earth "
                            f"(altitude_m={p['altitude_m']!r}, ecc={p['ecc']!r})")
        for name in ("q_TH0", "q_CT0", "sun_H0"):
            if np.linalg.norm(p[name]) < 1e-12:
                problems.append(f"{name} must be non-zero, got {p[name].tolist()}")
        if np.any(np.abs(p["h_wheels_C0"]) > p["wheel_h_max"]):
            problems.append(f"h_wheels_C0 must lie within +-wheel_h_max={p['wheel_h_max'].tolist()}, "
                            f"got {p['h_wheels_C0'].tolist()}")
        if problems:
            raise ParameterError(f"block {SPEC.name}: " + "; ".join(problems))
        I_T, I_T_inv = inertia_tuples(p["I_T"])
        I_C, I_C_inv = inertia_tuples(p["I_C"])
        self.model = Model(bool(p["j2_on"]), 1.0 / p["m_C"], I_T, I_T_inv, I_C, I_C_inv)
        # the same constants for the compiled step (kernels.py's prm layout)
        self._k = kernels()
        self._prm = np.array((MU, J2, R_E, float(self.model.j2_on), self.model.inv_mass_C,
                              *I_T, *I_T_inv, *I_C, *I_C_inv))
        # compile (or load from the disk cache) now, at instantiation, not inside the first step
        warm = np.zeros(29)
        warm[0], warm[15], warm[22] = 7e6, 1.0, 1.0
        self._k.rk4_step(warm, 0.1, self._prm, np.zeros(3), np.zeros(3))
        self._F_max = tuple(p["thrust_max"].tolist())
        self._F_scale = tuple(p["thrust_scale"].tolist())
        self._T_max = tuple(p["wheel_torque_max"].tolist())
        self._h_max = tuple(p["wheel_h_max"].tolist())
        self._x = np.empty(0)  # the state (propagator layout), one float64 array between steps

    # -- Block contract ---------------------------------------------------
    def initialize(self, t0: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Set the state at ``t0`` from the parameters; outputs at ``t0``."""
        p = self.params
        r_T, v_T = elements_to_inertial(R_E + p["altitude_m"], p["ecc"], p["inclination_rad"],
                                        p["raan_rad"], p["argp_rad"], p["arg_lat_rad"])
        D_HI_t, w_IH = hill_frame(r_T, v_T, self._pert(r_T))
        D_HI = np.array(D_HI_t).reshape(3, 3)
        dr, dv = hill_to_inertial(p["r_TC_H0"], p["v_TC_H0"], D_HI, np.array(w_IH))
        q_TI = frames.compose(frames.canonical(p["q_TH0"]), frames.quat(D_HI))
        q_CI = frames.compose(frames.canonical(p["q_CT0"]), q_TI)
        self._x = np.concatenate([r_T, v_T, dr, dv, q_TI, p["omega_IT_T0"], q_CI,
                                  p["omega_IC_C0"], p["h_wheels_C0"]]).astype(float)
        sun_I = D_HI.T @ (p["sun_H0"] / np.linalg.norm(p["sun_H0"]))
        self._sun_I = tuple(sun_I.tolist())
        self._sun_arr = np.array(self._sun_I)
        self.gyro = Gyro(p["gyro_bias_C"], p["gyro_sigma"], p["gyro_seed"])
        return self._outputs(ZERO3, ZERO3)

    def step(self, t: float, dt: float, u: Mapping[str, Any]) -> dict[str, Any]:
        """Advance from ``t`` to ``t + dt`` with ``F_C``, ``T_C`` held; outputs at ``t + dt``.

        The step is split into ``ceil(dt / max_step_s)`` equal RK4 sub-steps;
        the wheel limits are re-applied at each sub-step.

        Raises
        ------
        PortError
            ``F_C`` or ``T_C`` not three finite numbers, or ``dt < 0``.
        """
        F_cmd = _vec3(u, "F_C", t)
        T_cmd = _vec3(u, "T_C", t)
        if not dt > 0.0:
            if dt == 0.0:
                return self._outputs(ZERO3, ZERO3)
            raise PortError(f"{SPEC.name} at t={t:.6g} s: step size must be >= 0, got {dt!r}")
        n = max(1, math.ceil(dt / self.params["max_step_s"] - 1e-9))
        h = dt / n
        # a thruster's scale error scales its limit too: clip to the nominal limit, then scale
        # (x * 1.0 is exact, so the default is bit-identical to no scale factor)
        F = scale_force(saturate_force(F_cmd, self._F_max), self._F_scale)
        x, h_max, rk4_step, prm, F_arr = self._x, self._h_max, self._k.rk4_step, self._prm, np.array(F)
        h_w = x[26:29].tolist()  # the wheel momenta as floats (the state stays one array)
        taus = []
        for _ in range(n):
            tau = wheel_torque(T_cmd, h_w, self._T_max, h_max, h)
            # propagator.rk4_step compiled (kernels.py): the same bits, ~1/10 of the time
            x = rk4_step(x, h, prm, F_arr, np.array(tau))
            h_w = x[26:29].tolist()
            if abs(h_w[0]) > h_max[0] or abs(h_w[1]) > h_max[1] or abs(h_w[2]) > h_max[2]:
                # the limit is met exactly in exact arithmetic; clip the rounding
                h_w = [min(max(v, -hm), hm) for v, hm in zip(h_w, h_max)]
                x[26:29] = h_w  # x is the kernel's fresh array
            taus.append(tau)
        self._x = x
        tau_mean = taus[0] if n == 1 else tuple(sum(c) / n for c in zip(*taus))
        return self._outputs(F, tau_mean)

    # -- absolute states (for tests and plots) ------------------------------
    @property
    def x(self) -> tuple[float, ...]:
        """The state, 29 floats in the ``propagator`` layout."""
        return tuple(self._x.tolist())

    @property
    def r_T_I(self) -> np.ndarray:
        """Target position in {I} [m], (3,)."""
        return np.array(self.x[0:3])

    @property
    def v_T_I(self) -> np.ndarray:
        """Target velocity in {I} [m/s], (3,)."""
        return np.array(self.x[3:6])

    @property
    def r_C_I(self) -> np.ndarray:
        """Chaser position in {I} [m], (3,) (rounded to ~1e-9 m by the addition)."""
        return np.array(self.x[0:3]) + np.array(self.x[6:9])

    @property
    def v_C_I(self) -> np.ndarray:
        """Chaser velocity in {I} [m/s], (3,)."""
        return np.array(self.x[3:6]) + np.array(self.x[9:12])

    # -- internals ----------------------------------------------------------
    def _pert(self, r_T: Any) -> tuple[float, float, float]:
        return j2_acceleration(*r_T) if self.model.j2_on else ZERO3

    def _outputs(self, F: tuple, tau: tuple) -> dict[str, Any]:
        x = self._x
        # the Hill frame, rotations and quaternions compiled (kernels.outputs: the same
        # operations as orbit.hill_frame and rotation_kernels); the gyro's noise stays here
        w_C_h = x[23:29].tolist()
        tail = np.array((*self.gyro.measure(w_C_h[0:3]), *w_C_h[3:6], *F, *tau))
        flat = np.empty(52)
        self._k.outputs(x, self._prm, self._sun_arr, tail, flat)
        # FlatOutputs: the output check and the FMU read the one array, not 16 slices
        y = FlatOutputs(zip(_OUTPUT_NAMES, map(flat.__getitem__, _OUTPUT_VIEWS)))
        y.flat = flat
        return y

    def _outputs_python(self, F: tuple, tau: tuple) -> dict[str, Any]:
        """The outputs on Python floats: the reference ``kernels.outputs`` is tested against."""
        x = self.x
        rT, vT, dr, dv = x[0:3], x[3:6], x[6:9], x[9:12]
        q_TI, w_T, q_CI, w_C = x[12:16], x[16:19], x[19:23], x[23:26]
        D_HI, w_IH = hill_frame(rT, vT, self._pert(rT))
        D_CI = dcm_rows(q_CI)
        r_H = mat_vec(D_HI, dr)
        v_H = mat_vec(D_HI, dv)
        # Hill-frame derivative: subtract omega_IH x r (transport theorem)
        wx, _, wz = w_IH
        v_H = (v_H[0] + wz * r_H[1], v_H[1] - wz * r_H[0] + wx * r_H[2], v_H[2] - wx * r_H[1])
        r_C = mat_vec(D_CI, dr)
        # one array for all outputs, handed out as slices (16 separate arrays cost 3x more)
        flat = np.array((
            *r_H, *v_H, -r_C[0], -r_C[1], -r_C[2], *mat_vec(D_CI, dv),
            *canonical(q_TI), *w_T, *canonical(q_CI), *w_C,
            *compose_inv(q_TI, q_CI), *quat_from_rows(D_HI),
            *mat_vec(D_CI, self._sun_I), *mat_vec(dcm_rows(q_TI), self._sun_I),
            *self.gyro.measure(w_C), *x[26:29], *F, *tau))
        return {name: flat[a:b] for name, a, b in _OUTPUT_SLICES}


def _slices() -> tuple[tuple[str, int, int], ...]:
    out, a = [], 0
    for p in SPEC.outputs:
        out.append((p.name, a, a + p.size))
        a += p.size
    return tuple(out)


# the order of the values in _outputs follows SPEC.outputs (a test checks every port)
_OUTPUT_SLICES = _slices()
_OUTPUT_NAMES = tuple(name for name, _, _ in _OUTPUT_SLICES)
_OUTPUT_VIEWS = tuple(slice(a, b) for _, a, b in _OUTPUT_SLICES)


def _vec3(u: Mapping[str, Any], name: str, t: float) -> tuple[float, float, float]:
    """Input ``name`` as three finite floats (missing: zeros)."""
    if name not in u:
        return ZERO3
    value = u[name]
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (3,):
        vals = value.tolist()  # what the FMU wrapper hands over: no asarray/reshape (~1 us)
    else:
        try:
            vals = np.asarray(value, dtype=float).reshape(-1).tolist()
        except (TypeError, ValueError):
            raise PortError(f"{SPEC.name}.{name} at t={t:.6g} s: expected 3 real values, got {value!r}") from None
    if len(vals) != 3:
        raise PortError(f"{SPEC.name}.{name} at t={t:.6g} s: expected 3 values, got {len(vals)}")
    if not (math.isfinite(vals[0]) and math.isfinite(vals[1]) and math.isfinite(vals[2])):
        raise PortError(f"{SPEC.name}.{name} at t={t:.6g} s: not finite: {vals}")
    return vals[0], vals[1], vals[2]
