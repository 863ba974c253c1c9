"""ICP: register measured stereo points onto the target model (Terui §2.4, Fig. 6).

The measured set P (stereo points in {C}) is matched to the model set X
(front-surface points in {T}). The pose is the paper's: a model point X_T maps
into {C} by ``p_C = r_CT_C + D_CT X_T`` with ``D_CT = dcm(q_TC).T``.

Each iteration (Fig. 6, boxes 3-7): transform P into {T} with the current
pose, find the closest model point of each (:mod:`~rpo.blocks.estimator.nearest`,
built once per call on the model points), drop bad pairs (adaptive distance gate + trimming),
solve for the pose, and stop when the change of the mean pair distance is at
most T_E or after T_m iterations.

Two solvers:

* ``"point_to_point"``: Besl & McKay with Horn's closed form
  (:mod:`rpo.blocks.estimator.horn`), the paper's method. It solves for the
  absolute pose from the pairs, so nothing accumulates; it creeps along large
  flat faces (30-40 iterations).
* ``"point_to_plane"``: Chen & Medioni, linearised least squares on the
  distances along the model normals, ~8 iterations. A step that raises the
  mean error is undone and replaced by a Horn step (the guard against the
  rare divergence of the linearisation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import ParameterError
from rpo.blocks.estimator.horn import horn_absolute_orientation
from rpo.blocks.estimator.nearest import NearestPoints
from rpo.blocks.frames import canonical, dcm, quat

__all__ = ["IcpConfig", "IcpResult", "icp"]

VARIANTS = ("point_to_point", "point_to_plane")

# The nearest-neighbour queries are most of ICP's time (~1 ms CPU each for
# ~1700 points on 1000, ~10 per image). scipy can split a query over threads
# that release the GIL (the results do not depend on the count), and in the
# main job the master runs nothing else during the estimator's image step. But
# on the shared 2-core machine (load 11-14) two threads were slower: a
# registration took 15.4 ms (min of 60) / 32 ms (median) against 11.5 / 20 ms
# with one, as a query waits for its descheduled half; a campaign that fills
# every core is the same case. So one thread by default; QUERY_WORKERS = 2 is
# the lever bench/bench_estimator_cycle.py measures (issue 13.5). Later, one query alone
# (1400 points on 1000, load 4-7): 0.47 ms wall at best on one thread, 0.57 ms on two, CPU
# 0.85 -> 1.17 ms (medians): scipy starts its threads on every call, and on a query this small
# that costs more than the split saves (docs/performance.md, the estimator between images).
# With pykdtree installed (nearest.py, the default since round 6) the count does not apply.
QUERY_WORKERS = 1


@dataclass(frozen=True)
class IcpConfig:
    """Parameters of :func:`icp`.

    Parameters
    ----------
    max_iterations : int
        T_m, the iteration limit (Fig. 6).
    tolerance : float
        T_E: stop when the mean pair distance changes by at most this [m].
    variant : str
        ``"point_to_plane"`` or ``"point_to_point"`` (Besl-McKay + Horn).
    gate_k : float
        Adaptive distance gate: a pair is used if its distance is at most
        ``gate_k`` x the median pair distance, clipped to
        [``gate_floor``, ``max_distance``].
    gate_floor : float
        Smallest gate [m] (about the stereo noise plus the model sampling).
    max_distance : float
        Largest pair distance ever used [m].
    trim_fraction : float
        Fraction of the gated pairs with the largest distances also dropped,
        in [0, 0.9].
    min_points : int
        Fewest measured points / used pairs to attempt or accept a solution.
    max_rotation_deg : float
        Divergence guard: largest accepted rotation away from the initial
        attitude [deg].
    max_translation : float
        Divergence guard: largest accepted translation away from the initial
        position [m].
    point_weight : float
        Point-to-plane only: weight of an added point-to-point term (0 = pure
        point-to-plane); a small value stops sliding along flat faces.
    robust_k : float
        Point-to-plane only: Cauchy weights ``1 / (1 + (r / (robust_k s))^2)``
        on the point-to-plane residuals ``r``, ``s`` their robust scale
        (1.4826 x median |r|), so the heavy tail of the stereo depth errors
        pulls less; 2.385 is the Cauchy constant of 95 % efficiency on
        Gaussian residuals. 0: plain least squares (every pair weighs the same).
    """

    max_iterations: int = 40
    tolerance: float = 1e-4
    variant: str = "point_to_plane"
    gate_k: float = 5.0
    gate_floor: float = 0.05
    max_distance: float = 2.0
    trim_fraction: float = 0.0
    min_points: int = 10
    max_rotation_deg: float = 30.0
    max_translation: float = 3.0
    point_weight: float = 0.0
    robust_k: float = 2.385

    def __post_init__(self) -> None:
        problems = []
        if self.variant not in VARIANTS:
            problems.append(f"variant={self.variant!r} (one of {VARIANTS})")
        if self.max_iterations < 1:
            problems.append(f"max_iterations={self.max_iterations} (>= 1)")
        if self.tolerance < 0:
            problems.append(f"tolerance={self.tolerance} (>= 0 m)")
        if not 0 < self.gate_floor <= self.max_distance:
            problems.append(f"gate_floor={self.gate_floor}, max_distance={self.max_distance} (0 < floor <= max)")
        if not 0.0 <= self.trim_fraction <= 0.9:
            problems.append(f"trim_fraction={self.trim_fraction} (in [0, 0.9])")
        if self.min_points < 3:
            problems.append(f"min_points={self.min_points} (>= 3)")
        if not (self.robust_k == 0.0 or self.robust_k > 0.0):  # NaN fails both
            problems.append(f"robust_k={self.robust_k} (0 or > 0)")
        if problems:
            raise ParameterError("IcpConfig: " + "; ".join(problems))


@dataclass(frozen=True)
class IcpResult:
    """Output of :func:`icp`.

    Attributes
    ----------
    q_TC : (4,) ndarray
        Estimated quaternion {C} -> {T}, scalar-last, w >= 0.
    r_CT_C : (3,) ndarray
        Estimated chaser -> target position in {C} [m].
    residual : float
        RMS distance of the used pairs at the final pose [m].
    iterations : int
        Iterations run.
    n_used : int
        Pairs used at the final pose (after gate and trimming).
    converged : bool
        True if the T_E test stopped the loop (not T_m).
    ok : bool
        False when the result must not be used (``reason`` says why); the
        initial pose is then returned.
    reason : str
        Why it stopped or failed.
    """

    q_TC: np.ndarray
    r_CT_C: np.ndarray
    residual: float
    iterations: int
    n_used: int
    converged: bool
    ok: bool
    reason: str


def _fail(q0: np.ndarray, r0: np.ndarray, reason: str, iterations: int = 0, n_used: int = 0) -> IcpResult:
    return IcpResult(canonical(q0), np.array(r0, dtype=float), float("nan"), iterations, n_used, False, False, reason)


def _select(d: np.ndarray, config: IcpConfig) -> np.ndarray:
    """Indices of the pairs kept by the adaptive gate and the trimming."""
    finite = np.isfinite(d)
    if not finite.any():
        return np.zeros(0, dtype=np.intp)
    gate = np.clip(config.gate_k * np.median(d[finite]), config.gate_floor, config.max_distance)
    keep = np.flatnonzero(finite & (d <= gate))
    n_trim = int(config.trim_fraction * keep.size)
    if n_trim:
        keep = keep[np.argpartition(d[keep], keep.size - n_trim - 1)[: keep.size - n_trim]]
    return keep


def _plane_step(x: np.ndarray, y: np.ndarray, n: np.ndarray, point_weight: float,
                robust_k: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Small rotation (rotvec) and translation moving x onto the planes (y, n).

    Linearised ``((I + [w x]) x + t - y) . n = 0`` in the least-squares
    sense, plus ``point_weight`` x the point-to-point residual
    ``(I + [w x]) x + t - y``: a weak pull along the planes, so that a flat
    face does not let the solution slide. Solved by the 6x6 normal equations;
    ``lstsq``'s minimum-norm solution leaves unobservable directions unchanged
    instead of blowing up.

    With ``robust_k > 0`` each plane row is weighted by its Cauchy weight
    (:class:`IcpConfig`), one re-weighting per ICP iteration (IRLS). By hand
    because the step is a 6 x 6 linear solve per iteration: scipy's
    ``least_squares(loss="cauchy")`` solves the same problem, at ~1 ms of call
    overhead per iteration.
    """
    A = plane_rows(x, n)
    e = x - y
    b = -np.einsum("ij,ij->i", e, n)
    w = _cauchy_weights(b, robust_k)
    if w is None:
        H, g = A.T @ A, A.T @ b
    else:
        Aw = A * w[:, None]
        # numpy's own loops, not BLAS: a BLAS product of these operands rounds differently when the
        # FMU is stepped from libcosim's worker thread, and ICP's stopping test amplifies the last bit
        H, g = np.einsum("ij,ik->jk", Aw, A), np.einsum("ij,i->j", Aw, b)
    if point_weight > 0:
        # point term: J = [-[x]x, I], r = e; sum J^T J and -J^T r in closed form
        sx = x.sum(axis=0)
        xx = x.T @ x
        Hrr = np.trace(xx) * np.eye(3) - xx
        Hrt = np.array([[0.0, -sx[2], sx[1]], [sx[2], 0.0, -sx[0]], [-sx[1], sx[0], 0.0]])
        H = H + point_weight * np.block([[Hrr, Hrt], [Hrt.T, len(x) * np.eye(3)]])
        g = g + point_weight * np.concatenate((-_cross_into(x, e, np.empty(x.shape)).sum(axis=0), -e.sum(axis=0)))
    sol, *_ = np.linalg.lstsq(H, g, rcond=1e-10)
    return sol[:3], sol[3:]


def plane_rows(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Rows ``A_i = [(x_i x n_i)^T, n_i^T]`` of the linearised point-to-plane residuals, (k, 6).

    A small rotation ``w`` and shift ``t`` of the points ``x`` change the
    residual ``(x_i - y_i) . n_i`` by ``A_i [w; t]``: the rows ICP's step
    solves and the fit covariance's Hessian ``A^T A`` sums
    (:mod:`rpo.blocks.estimator.fit_covariance`).
    """
    A = np.empty((len(x), 6))
    _cross_into(x, n, A[:, :3])
    A[:, 3:] = n
    return A


def _cross_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` into ``out``, with ``np.cross``'s products and differences, bit for bit.

    ``np.cross`` on (n, 3) rows moves axes and allocates per call: twice the time at ICP's sizes.
    """
    a0, a1, a2, b0, b1, b2 = a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2]
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out


def _cauchy_weights(b: np.ndarray, robust_k: float) -> np.ndarray | None:
    """Cauchy weights of the plane residuals ``b`` (:class:`IcpConfig`); None for plain least squares.

    None too when every pair is already on its plane (zero robust scale): there is nothing to weigh.
    """
    if not robust_k > 0.0:
        return None
    scale = 1.4826 * float(np.median(np.abs(b)))
    if not scale > 0.0:
        return None
    u = b / (robust_k * scale)
    return 1.0 / (1.0 + u * u)


@dataclass(frozen=True)
class _Problem:
    """The checked inputs of one :func:`icp` call, built by :func:`_prepare`.

    ``normals_T`` is None for point-to-point (the normals are not used).
    """

    P: np.ndarray  # (n, 3) measured points in {C} [m], finite rows only
    X: np.ndarray  # (m, 3) model points in {T} [m]
    normals_T: np.ndarray | None  # (m, 3) model normals in {T}, point-to-plane only
    tree: NearestPoints  # on X, built once per call
    q0: np.ndarray  # initial quaternion {C} -> {T}
    r0: np.ndarray  # initial chaser -> target position in {C} [m]
    config: IcpConfig


@dataclass(frozen=True)
class _LoopEnd:
    """Where the iteration loop stopped: the pose, or why it failed."""

    D_TC: np.ndarray
    r: np.ndarray
    iterations: int
    converged: bool
    reason: str
    failed: bool = False
    n_used: int = 0
    d: np.ndarray | None = None  # pair distances at this pose, when the loop queried it last


def _prepare(points_C: np.ndarray, model_points_T: np.ndarray, model_normals_T: np.ndarray | None,
             q0: np.ndarray, r0: np.ndarray, config: IcpConfig) -> tuple[_Problem | None, str]:
    """Check and convert the inputs of :func:`icp`.

    Returns
    -------
    problem : _Problem or None
        The checked inputs, None when ICP cannot run.
    reason : str
        Why it cannot run (``""`` when it can).
    """
    P = np.asarray(points_C, dtype=float).reshape(-1, 3) if np.size(points_C) else np.zeros((0, 3))
    P = P[np.isfinite(P).all(axis=1)]
    X = np.asarray(model_points_T, dtype=float).reshape(-1, 3) if np.size(model_points_T) else np.zeros((0, 3))
    if len(P) < config.min_points:
        return None, f"too few measured points: {len(P)} < min_points={config.min_points}"
    if len(X) < config.min_points:
        return None, f"too few model points: {len(X)} < min_points={config.min_points}"
    # a line or a single point leaves a rotation unobservable: refuse rather than return an arbitrary one
    sv = np.linalg.svd(P - P.mean(axis=0), compute_uv=False)
    if sv[1] <= 1e-6 * max(sv[0], 1e-12):
        return None, "degenerate measured points (all on one line or one point)"
    normals = None
    if config.variant == "point_to_plane":
        if model_normals_T is None or np.shape(model_normals_T) != X.shape:
            return None, "point_to_plane needs model normals of the model points' shape"
        normals = np.asarray(model_normals_T, dtype=float)
    return _Problem(P, X, normals, NearestPoints(X), q0, r0, config), ""


def _horn_pose(y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Absolute pose (D_TC, r_CT_C) from model points y in {T} paired with p in {C}."""
    D_CT, r = horn_absolute_orientation(y, p)
    return D_CT.T, r


def _plane_pose(D_TC: np.ndarray, r: np.ndarray, x: np.ndarray, y: np.ndarray, n: np.ndarray,
                point_weight: float, robust_k: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Pose after one linearised point-to-plane step from (D_TC, r)."""
    w, t = _plane_step(x, y, n, point_weight, robust_k)
    D_TC = Rotation.from_rotvec(w).as_matrix() @ D_TC
    return D_TC, r - D_TC.T @ t  # x' = R x + t  <=>  D_TC' = R D_TC, r' = r - D_CT' t


def _iterate(pb: _Problem) -> _LoopEnd:
    """Fig. 6 boxes 3-7: pair, gate, solve until T_E or T_m."""
    cfg, plane = pb.config, pb.normals_T is not None
    D_TC, r = dcm(pb.q0), pb.r0.copy()
    best = None  # (mean error, points, pairs) of the last accepted point-to-plane pose (the guard)
    prev_e, m = np.inf, 0
    for m in range(1, cfg.max_iterations + 1):
        x = (pb.P - r) @ D_TC.T  # measured points in {T}: x = D_TC (p - r)
        d, idx = pb.tree.query(x, cfg.max_distance, workers=QUERY_WORKERS)
        keep = _select(d, cfg)
        if keep.size < cfg.min_points:
            return _LoopEnd(D_TC, r, m, False, f"too few pairs within the gate: {keep.size} < {cfg.min_points}",
                            failed=True, n_used=keep.size)
        e = float(d[keep].mean())
        if abs(prev_e - e) <= cfg.tolerance:
            return _LoopEnd(D_TC, r, m, True, "converged", d=d)  # the pose of this query: _finish reuses d
        y = pb.X[idx[keep]]
        if plane and best is not None and e > best[0] * (1.0 + 1e-3):
            # the linearised step made things worse: one Horn step from the pairs of the pose before it
            D_TC, r = _horn_pose(best[2], best[1])
            prev_e, best = best[0], None
            continue
        if plane:
            best = (e, pb.P[keep], y)
            D_TC, r = _plane_pose(D_TC, r, x[keep], y, pb.normals_T[idx[keep]], cfg.point_weight, cfg.robust_k)
        else:
            D_TC, r = _horn_pose(y, pb.P[keep])
        prev_e = e
    return _LoopEnd(D_TC, r, m, False, "max_iterations reached")


def _finish(pb: _Problem, end: _LoopEnd) -> IcpResult:
    """Check the final pose (finite, within the divergence guard, enough pairs) and score it."""
    cfg, q0, r0, m, r = pb.config, pb.q0, pb.r0, end.iterations, end.r
    q = quat(end.D_TC)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(r))):
        return _fail(q0, r0, "diverged: non-finite pose", m)
    d = end.d
    if d is None:
        d, _ = pb.tree.query((pb.P - r) @ end.D_TC.T, cfg.max_distance, workers=QUERY_WORKERS)
    keep = _select(d, cfg)
    rot = np.degrees(float((Rotation.from_quat(q0).inv() * Rotation.from_quat(q)).magnitude()))
    shift = float(np.linalg.norm(r - r0))
    if rot > cfg.max_rotation_deg or shift > cfg.max_translation:
        return _fail(q0, r0, f"diverged: moved {rot:.1f} deg / {shift:.2f} m from the initial pose "
                     f"(limits {cfg.max_rotation_deg} deg / {cfg.max_translation} m)", m, keep.size)
    if keep.size < cfg.min_points:
        return _fail(q0, r0, f"too few pairs at the final pose: {keep.size} < {cfg.min_points}", m, keep.size)
    residual = float(np.sqrt(np.mean(d[keep] ** 2)))
    return IcpResult(q, r, residual, m, int(keep.size), end.converged, True, end.reason)


def icp(points_C: np.ndarray, model_points_T: np.ndarray, model_normals_T: np.ndarray | None,
        q_TC0: np.ndarray, r_CT_C0: np.ndarray, config: IcpConfig = IcpConfig()) -> IcpResult:
    """Register measured points onto the model, from an initial pose.

    Parameters
    ----------
    points_C : (n, 3) ndarray
        Measured surface points in {C} [m] (non-finite rows are dropped).
    model_points_T : (m, 3) ndarray
        Model points in {T} [m] (the front-surface model).
    model_normals_T : (m, 3) ndarray or None
        Outward unit normals of the model points in {T} (point-to-plane).
    q_TC0 : (4,) ndarray
        Initial (predicted) quaternion {C} -> {T}, scalar-last.
    r_CT_C0 : (3,) ndarray
        Initial (predicted) chaser -> target position in {C} [m].
    config : IcpConfig
        Iteration limits, solver and outlier gate.

    Returns
    -------
    IcpResult
        The pose with ``ok=True``, or ``ok=False`` and a ``reason`` (too
        few points, degenerate points, divergence); never raises for these.

    References
    ----------
    Terui, §2.4 and Fig. 6; Besl & McKay (1992); Horn (1987);
    Chen & Medioni (1992) for point-to-plane.
    """
    q0 = np.asarray(q_TC0, dtype=float)
    r0 = np.asarray(r_CT_C0, dtype=float)
    problem, reason = _prepare(points_C, model_points_T, model_normals_T, q0, r0, config)
    if problem is None:
        return _fail(q0, r0, reason)
    end = _iterate(problem)
    if end.failed:
        return _fail(q0, r0, end.reason, end.iterations, end.n_used)
    return _finish(problem, end)
