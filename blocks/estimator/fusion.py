"""The two filters run together: initialisation, gating, coasting and latency.

Time line. The block calls :meth:`Fusion.set_inputs` with the inputs held over
its coming step, then (possibly) :meth:`Fusion.fuse` for image measurements
whose release time ``t_capture + latency_s`` has come, then
:meth:`Fusion.advance` over the step. Every step start is kept in a short
history (state snapshot and held inputs), so that a measurement is fused *at
its capture time*: the filters go back to the snapshot before ``t_capture``,
predict to ``t_capture``, update, and are re-propagated through the stored
inputs to the present (the history is rewritten on the way). This is exact
for any latency shorter than the history, and with zero latency it reduces to
an update at ``t_capture``.

Initialisation: the first measurement that passes the ICP checks sets
``r_TC_H = -D_HC r_CT_C``, ``q_TI = q_TC (x) q_CI`` with the measurement
covariance, and the velocity and rate from their guesses with the stated
standard deviations. ``max_rejections`` consecutive gate rejections of
measurements that passed the ICP checks re-initialise the same way (the
filter, not the images, is then presumed lost).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import block_diag
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.ekf import AttitudeFilter, PositionFilter
from rpo.blocks.estimator.measurement import ImageMeasurement
from rpo.blocks.estimator.models import propagate_attitude
from rpo.blocks.estimator.reliability import Classification, ReliabilityConfig, classify_gate, is_trusted
from rpo.blocks.frames import canonical, dcm


@dataclass(frozen=True)
class FusionConfig:
    """Models and noise of the two filters (see ``blocks/estimator/spec.py``)."""

    n: float  #: mean motion [rad/s]
    m_C: float  #: chaser mass [kg]
    I_T: np.ndarray  #: (3, 3) target inertia [kg m^2]
    q_acc: float  #: [m^2/s^3]
    q_alpha: float  #: [rad^2/s^3]
    R_r_C: np.ndarray  #: (3, 3) ICP position noise covariance in {C} [m^2]
    R_att: np.ndarray  #: (3, 3) attitude measurement covariance [rad^2]
    v_TC_H0: np.ndarray  #: (3,) velocity guess [m/s]
    omega_IT_T0: np.ndarray  #: (3,) rate guess [rad/s]
    sigma_v0: float
    sigma_omega0: float
    reliability: ReliabilityConfig
    max_rejections: int = 3
    history_s: float = 30.0  #: span of the state history [s]
    #: ICP noise std along x_K, y_K, z_K at ``reference_range`` [m] with the rig mounting D_KC: when
    #: given, R_r_C grows beyond that range as range (x_K, y_K) and range^2 (depth z_K), the stereo
    #: error growth; None keeps R_r_C at every range
    sigma_r_K: np.ndarray | None = None
    D_KC: np.ndarray | None = None
    reference_range: float = 20.0
    use_fit_covariance: bool = True  #: a measurement's own R_att (False: the range law only)

    def R_att_at(self, r_CT_C: np.ndarray) -> np.ndarray:
        """ICP attitude noise covariance for a measurement at ``r_CT_C`` [rad^2].

        Beyond ``reference_range`` the standard deviation grows as range^2.5
        (variance range^5): measured against the renderer's ground truth, ICP's
        attitude error per axis on the default target is 0.73 deg RMS at 20 m,
        1.1 at 25 m, 1.4 at 30 m, 2.5 at 35 m and 5 at 40 m (40 random poses each,
        prediction 1.5 deg off); range^2 (0.86 deg at 20 m -> 3.4 deg at 40 m)
        understated it beyond 35 m, and an understated R makes the NIS gate
        and the reliability label overconfident.
        """
        rho = float(np.linalg.norm(r_CT_C)) / self.reference_range
        return self.R_att * rho**5 if self.sigma_r_K is not None and rho > 1.0 else self.R_att

    def R_att_for(self, m: ImageMeasurement) -> np.ndarray:
        """Attitude noise covariance of one measurement [rad^2] in {T}.

        The fit's own covariance (``m.R_att``, from its point-to-plane
        Hessian, :mod:`rpo.blocks.estimator.fit_covariance`) with every
        eigenvalue raised to at least ``R_att``'s (the configured noise up to
        ``reference_range``, which also holds the chaser's attitude knowledge
        error); without one, the range law :meth:`R_att_at`.
        """
        if not self.use_fit_covariance or m.R_att is None or not np.all(np.isfinite(m.R_att)):
            return self.R_att_at(m.r_CT_C)
        lam, V = np.linalg.eigh(m.R_att)
        lam = np.maximum(lam, float(np.linalg.eigvalsh(self.R_att).min()))
        return (V * lam) @ V.T

    def R_r_C_at(self, r_CT_C: np.ndarray) -> np.ndarray:
        """ICP position noise covariance in {C} for a measurement at ``r_CT_C`` [m^2]."""
        rho = float(np.linalg.norm(r_CT_C)) / self.reference_range
        if self.sigma_r_K is None or self.D_KC is None or not rho > 1.0:
            return self.R_r_C
        s = np.asarray(self.sigma_r_K, float) * np.array([rho, rho, rho * rho])
        return self.D_KC.T @ np.diag(s**2) @ self.D_KC


@dataclass
class _Entry:
    """State at a step start and the inputs held over that step."""

    t: float
    dt: float
    pos: object | None
    att: object | None
    q_CI: np.ndarray
    q_HI: np.ndarray
    a_H: np.ndarray


def _D_CH(q_CI: np.ndarray, q_HI: np.ndarray) -> np.ndarray:
    return dcm(q_CI) @ dcm(q_HI).T  # D_CH = D_CI D_HI^T


def rate_from_fix(q_TI_1: np.ndarray, q_TI_2: np.ndarray, dt: float, I_T: np.ndarray) -> np.ndarray:
    """Body rate omega_IT_T at the second of two attitudes ``dt`` apart [rad/s].

    The torque-free motion (Euler's equations, :func:`propagate_attitude`)
    from ``q_TI_1`` with the initial rate w1 must reach ``q_TI_2``: w1 by
    Gauss-Newton from the constant-rate guess (``dD_TI/dt = -[w x] D_TI``, so
    ``D_TI(2) = exp(-[w x] dt) D_TI(1)``), then propagated to the second
    time. Unique while the rotation over ``dt`` is under 180 deg (10 deg/s
    per axis over 5 s: 87 deg).

    Parameters
    ----------
    q_TI_1, q_TI_2 : (4,) ndarray
        Attitudes {I}->{T} at t and t + dt, scalar-last.
    dt : float
        Their time difference [s], > 0.
    I_T : (3, 3) ndarray
        Target inertia in {T} [kg m^2].
    """
    D_2 = dcm(q_TI_2)

    def miss(w: np.ndarray) -> np.ndarray:  # rotation from the propagated attitude to the measured one
        q, _ = propagate_attitude(q_TI_1, w, I_T, dt)
        return Rotation.from_matrix(D_2 @ dcm(q).T).as_rotvec()

    w = -Rotation.from_matrix(D_2 @ dcm(q_TI_1).T).as_rotvec() / float(dt)
    for _ in range(6):
        r = miss(w)
        if np.linalg.norm(r) < 1e-10:
            break
        eps = 1e-6
        J = np.column_stack([(miss(w + eps * e) - r) / eps for e in np.eye(3)])
        w = w - np.linalg.lstsq(J, r, rcond=None)[0]
    return propagate_attitude(q_TI_1, w, I_T, dt)[1]


class Fusion:
    """Position and attitude filters with history, gating and re-initialisation."""

    def __init__(self, cfg: FusionConfig) -> None:
        self.cfg = cfg
        self.pos = PositionFilter(cfg.n, cfg.q_acc)
        self.att = AttitudeFilter(cfg.I_T, cfg.q_alpha)
        self.initialized = False
        self.rejections = 0
        self.t = 0.0
        self.history: deque[_Entry] = deque()
        self.q_CI = np.array([0.0, 0.0, 0.0, 1.0])
        self.q_HI = np.array([0.0, 0.0, 0.0, 1.0])
        self.a_H = np.zeros(3)
        self.fix: tuple[float, np.ndarray] | None = None  # (t_capture, q_TI) of the last acquired attitude

    def start(self, t0: float) -> None:
        """Start the time line at ``t0`` [s]."""
        self.t = float(t0)
        self.history.clear()

    def set_inputs(self, q_CI: np.ndarray, q_HI: np.ndarray, F_C: np.ndarray) -> None:
        """Inputs held from now over the next step: attitudes and thrust [N] in {C}."""
        self.q_CI, self.q_HI = np.asarray(q_CI, float), np.asarray(q_HI, float)
        D_HC = _D_CH(self.q_CI, self.q_HI).T
        self.a_H = D_HC @ np.asarray(F_C, float) / self.cfg.m_C

    def advance(self, t: float, dt: float) -> None:
        """Record the step start ``t`` in the history and predict to ``t + dt`` [s].

        ``t`` comes from the caller (the master's ``t0 + n h``), so no time
        is accumulated here.
        """
        snap = (self.pos.snapshot(), self.att.snapshot()) if self.initialized else (None, None)
        self.history.append(_Entry(float(t), float(dt), *snap, self.q_CI, self.q_HI, self.a_H))
        if self.initialized:
            self.pos.predict(dt, self.a_H)
            self.att.predict(dt)
        self.t = float(t) + float(dt)
        while self.history and self.history[0].t < self.t - self.cfg.history_s:
            self.history.popleft()

    # -- state at a past time ---------------------------------------------
    def _locate(self, t: float) -> int | None:
        """Index of the history entry whose step holds ``t`` (None: now or later)."""
        last = len(self.history) - 1
        for k in range(last, -1, -1):
            e = self.history[k]
            if e.t <= t + 1e-9:
                # steps are contiguous: only past the newest step's end is "now"
                return None if k == last and t >= e.t + e.dt - 1e-9 else k
        return 0 if self.history else None  # older than the history: the caller reports it stale

    def _inputs_at(self, k: int | None) -> tuple[np.ndarray, np.ndarray]:
        return (self.q_CI, self.q_HI) if k is None else (self.history[k].q_CI, self.history[k].q_HI)

    def _go_to(self, t: float, k: int | None) -> None:
        """Put the filters at time ``t`` from the snapshot of entry ``k``."""
        if k is None:
            return
        e = self.history[k]
        self.pos.restore(e.pos)
        self.att.restore(e.att)
        tau = max(t, e.t) - e.t
        self.pos.predict(tau, e.a_H)
        self.att.predict(tau)

    def predicted_pose(self, t: float, r_CT_C0: np.ndarray, q_TC0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted ``(r_CT_C, q_TC)`` at ``t`` (the guess before initialisation)."""
        if not self.initialized:
            return np.asarray(r_CT_C0, float), canonical(q_TC0)
        k = self._locate(t)
        if k is not None and self.history[k].pos is None:
            return np.asarray(r_CT_C0, float), canonical(q_TC0)
        now = (self.pos.snapshot(), self.att.snapshot())
        self._go_to(t, k)
        q_CI, q_HI = self._inputs_at(k)
        out = self.pos.predicted_measurement(_D_CH(q_CI, q_HI)), self.att.predicted_q_TC(q_CI)
        self.pos.restore(now[0])
        self.att.restore(now[1])
        return out

    # -- fusing one released measurement ----------------------------------
    def fuse(self, m: ImageMeasurement) -> Classification:
        """Gate and fuse (or initialise from) one measurement at its capture time.

        An acquired measurement (``m.kind == "acquire"``) re-initialises the
        pose, keeping the filters' velocity and rate estimates when they run;
        one acquired to fix the rate (``"rate"``) re-initialises with the rate
        from the last acquired attitude (:meth:`rate_from_fix`).
        """
        if not m.ok:
            return Classification(False, m.reason)
        k = self._locate(m.t_capture)
        if k is not None and m.t_capture < self.history[0].t - 1e-9:
            return Classification(False, "stale: captured before the state history")
        q_CI, q_HI = self._inputs_at(k)
        D_CH = _D_CH(q_CI, q_HI)
        q_TI = canonical((Rotation.from_quat(m.q_TC) * Rotation.from_quat(q_CI)).as_quat())  # D_TI = D_TC D_CI
        usable = k is None or self.history[k].pos is not None
        running = self.initialized and usable
        if running:
            now = (self.pos.snapshot(), self.att.snapshot())
            self._go_to(m.t_capture, k)
        if m.kind in ("acquire", "rate") or not running:
            rates = self._rates(m, q_TI, running)
            verdict = Classification(True, f"ok (initialised{', acquired' if m.kind != 'track' else ''})",
                                     initialised=True)
            self._initialize(m, D_CH, q_TI, rates)
            self.fix = (m.t_capture, q_TI)
        else:
            R_r = self.cfg.R_r_C_at(m.r_CT_C)
            ip = self.pos.innovation(m.r_CT_C, D_CH, R_r)
            R_a = self.cfg.R_att_for(m)
            ia = self.att.innovation(q_TI, R_a)
            verdict = classify_gate(ip.nis, ia.nis, self.cfg.reliability)
            if not verdict.reliable:
                self.rejections += 1
                if self.rejections < self.cfg.max_rejections:
                    self.pos.restore(now[0])
                    self.att.restore(now[1])
                    return verdict
                verdict = Classification(True, f"re-initialised after {self.rejections} rejections ({verdict.reason})",
                                         initialised=True)
                # the pose restarts from the fit; the velocity and rate the filters had run up are kept, as
                # on a re-acquisition: the rate guess would put the next prediction tens of degrees off at a
                # fast tumble (issue 11). The next image still checks the rate (fix, initialised).
                self._initialize(m, D_CH, q_TI, self._running_rates())
                self.fix = (m.t_capture, q_TI)
            else:
                self.pos.update(m.r_CT_C, D_CH, R_r)
                self.att.update(q_TI, R_a)
                self.rejections = 0
        # the label: the estimate after this fusion is trusted within the confidence bound, and it was
        # checked. A fix that (re)initialised the filters was not gated against anything: its covariance is
        # the fit's own, so a confidently wrong acquisition (a symmetric twin) would be labelled at once.
        # It stays unlabelled until a tracking measurement confirms it through the innovation gate.
        verdict = replace(verdict, trusted=not verdict.initialised
                          and is_trusted(self.att.P[:3, :3], self.cfg.reliability))
        self._replay(m.t_capture, k)
        return verdict

    def turn_since_fix(self, t: float, max_rate: float) -> float | None:
        """Largest rotation [rad] of the target away from the prediction at ``t`` since the last fix.

        The prediction carries the fix forward at the filter's rate (the
        guess, right after an acquisition); the truth can differ from it by at
        most ``(max_rate + |omega_est|) (t - t_fix)``. None without a fix.
        """
        if self.fix is None or not self.initialized or t < self.fix[0]:
            return None
        omega = float(np.linalg.norm(self.att.omega_IT_T))
        return (float(max_rate) + omega) * (t - self.fix[0])

    def would_pass(self, m: ImageMeasurement) -> bool:
        """Whether a measurement would pass the gates now (nothing changes).

        True before initialisation (the first measurement initialises).
        """
        k = self._locate(m.t_capture)
        if not m.ok or not self.initialized or (k is not None and self.history[k].pos is None):
            return bool(m.ok)
        q_CI, q_HI = self._inputs_at(k)
        q_TI = canonical((Rotation.from_quat(m.q_TC) * Rotation.from_quat(q_CI)).as_quat())
        now = (self.pos.snapshot(), self.att.snapshot())
        self._go_to(m.t_capture, k)
        ip = self.pos.innovation(m.r_CT_C, _D_CH(q_CI, q_HI), self.cfg.R_r_C_at(m.r_CT_C))
        ia = self.att.innovation(q_TI, self.cfg.R_att_for(m))
        self.pos.restore(now[0])
        self.att.restore(now[1])
        return classify_gate(ip.nis, ia.nis, self.cfg.reliability).reliable

    def _rates(self, m: ImageMeasurement, q_TI: np.ndarray, running: bool) -> tuple | None:
        """(v_TC_H, P_vv, omega_IT_T, P_ww) to initialise with; None: the guesses."""
        if m.kind == "rate" and self.fix is not None and m.t_capture > self.fix[0] + 1e-6:
            dt = m.t_capture - self.fix[0]
            omega = rate_from_fix(self.fix[1], q_TI, dt, self.cfg.I_T)
            # two attitude measurements dt apart: their difference's noise over dt (2 R / dt^2),
            # doubled for the correlation with the attitude at the second one, left out here
            P_ww = 4.0 * self.cfg.R_att_for(m) / dt**2
            v, P_vv = self._running_rates()[:2] if running else (self.cfg.v_TC_H0, self.cfg.sigma_v0**2 * np.eye(3))
            return v, P_vv, omega, P_ww
        if m.kind == "acquire" and running:  # re-acquired: the rates survive a lost pose
            return self._running_rates()
        return None

    def _running_rates(self) -> tuple:
        """(v_TC_H, P_vv, omega_IT_T, P_ww) of the running filters, to keep across a re-initialisation.

        The velocity's variance is raised to at least the initial ``sigma_v0**2`` per axis. A track
        is lost or re-initialised because its predictions stopped matching the images, and a wrong
        velocity is one way: a pose jump fused as a tracking update reads as velocity (0.13 m/s in
        an envelope run at 9.8 m). Kept with its converged variance, it moved every prediction
        0.65 m in 5 s, so every image was gated out and each re-acquisition lost the track again.
        """
        P_vv = self.pos.P[3:, 3:].copy()
        P_vv[np.diag_indices(3)] = np.maximum(np.diag(P_vv), self.cfg.sigma_v0**2)  # + a diagonal: still PSD
        return self.pos.x[3:].copy(), P_vv, self.att.omega_IT_T.copy(), self.att.P[3:, 3:].copy()

    def _initialize(self, m: ImageMeasurement, D_CH: np.ndarray, q_TI: np.ndarray, rates: tuple | None = None) -> None:
        c = self.cfg
        P_r = D_CH.T @ c.R_r_C_at(m.r_CT_C) @ D_CH
        v, P_vv, omega, P_ww = rates if rates is not None else (
            c.v_TC_H0, c.sigma_v0**2 * np.eye(3), c.omega_IT_T0, c.sigma_omega0**2 * np.eye(3))
        self.pos.initialize(-D_CH.T @ m.r_CT_C, np.array(v, float), block_diag(P_r, P_vv))
        self.att.initialize(q_TI, np.array(omega, float), block_diag(c.R_att_for(m), P_ww))
        self.initialized = True
        self.rejections = 0

    def _replay(self, t: float, k: int | None) -> None:
        """Re-propagate from ``t`` (inside entry ``k``'s step) to now, rewriting the history."""
        if k is None:
            return
        e = self.history[k]
        rest = e.t + e.dt - t
        self.pos.predict(rest, e.a_H)
        self.att.predict(rest)
        for j in range(k + 1, len(self.history)):
            e = self.history[j]
            e.pos, e.att = self.pos.snapshot(), self.att.snapshot()
            self.pos.predict(e.dt, e.a_H)
            self.att.predict(e.dt)

    # -- outputs ------------------------------------------------------------
    def outputs(self) -> dict[str, np.ndarray]:
        """Estimates now, with the current inputs (only when initialised)."""
        D_CH = _D_CH(self.q_CI, self.q_HI)
        P_C = self.pos.covariance_C(D_CH)
        return {
            "r_CT_C_est": self.pos.predicted_measurement(D_CH),
            "v_TC_C_est": self.pos.velocity_C(D_CH),
            "q_TC_est": self.att.predicted_q_TC(self.q_CI),
            "omega_IT_T_est": self.att.omega_IT_T.copy(),
            "P_diag": np.concatenate([np.diag(P_C), np.diag(self.att.P)]),
        }
