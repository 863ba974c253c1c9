"""Direct model-based stereo: refine a pose so that the right image matches the left through the model.

Why (``docs/blocks/vision.md``, "Round 8"): beyond ~25 m the ICP pose carries a bias that
follows the view, not the noise. A SAD window assumes one disparity over 13 x 13 px, while on
a face tilted away from the rig the disparity changes by ~0.25 px across it, and where the
texture's contrast sits on one side of the window the match takes that side's disparity.

Here the posed model says what the disparity is at each left pixel: a pixel ``(u, v)`` on a face
must look like the right image at ``(u - d, v)``, ``d = fx b / z`` from the ray's intersection
with that face. Levenberg-Marquardt on the Cauchy cost of

    r_i = L(u_i, v_i) - a R(u_i - d_i, v_i) - c

(gain ``a`` and offset ``c`` between the cameras; both images Gaussian-smoothed so that linear
interpolation between pixels is meaningful). For a small motion of the target in {C},
``p -> p + omega x (p - r) + t``, a ray's depth on its face changes by
``dz = (omega . ((p - r) x n) + n . t) / (n . k)`` (``k`` the ray with unit depth), so the
Jacobian is analytic: ``dr/dtheta = a g_x (-fx b / z^2) dz/dtheta``, ``g_x`` the right image's
column gradient.

The pixels are chosen once, at the start pose: those whose 5 x 5 neighbourhood shows one face
(edges, creases and the silhouette mix depths). A pixel whose ray meets another face at a trial
pose drops out of that trial. A step is taken only if it lowers the cost on the pixels both poses
share; re-choosing the pixels at every pose made the cost jump and the iteration wander by
+-1 deg.

No library does this: OpenCV's and scikit-image's registration align images without a model,
or depth maps; the ray queries are embree's, through the front surface's scene.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.front_surface import FrontSurfaceModel
from rpo.blocks.estimator.icp import plane_rows
from rpo.blocks.frames import dcm, quat

__all__ = ["DirectConfig", "DirectResult", "refine_direct"]


@dataclass(frozen=True)
class DirectConfig:
    """Parameters of :func:`refine_direct`: smoothing [px], edge margin [px], Cauchy constant,
    iteration limit, least pixels, the largest move from the start [deg], [m], the step
    below which it has converged [rad], [m], and the most pixels used."""

    sigma: float = 1.0
    edge_px: int = 2
    robust_k: float = 2.385
    iterations: int = 30
    min_pixels: int = 200
    max_move_deg: float = 5.0
    max_move_m: float = 0.5
    # 0.006 deg and 0.1 mm: two orders below the far fit's error (~1 deg, ~0.1 m), so a step
    # this small changes nothing a user sees; each trial re-casts every pixel's ray
    step_tol_rad: float = 1e-4
    step_tol_m: float = 1e-4
    # a nearer target shows more pixels than the fit needs (their errors are correlated): every
    # k-th in raster order, at most this many (18.7 m: half of 25 000 gave the same fits, 2x faster)
    max_pixels: int = 12000


@dataclass(frozen=True)
class DirectResult:
    """The refined pose (the start when not ``ok``), why, and the steps taken."""

    ok: bool
    reason: str
    q_TC: np.ndarray
    r_CT_C: np.ndarray
    n_pixels: int = 0
    iterations: int = 0


class _Pair:
    """The smoothed pair and the right image's column gradient, float64, on rows ``v0 .. v1 - 1``.

    Only the rows the pixels use are smoothed (the target covers a fifth of the frame at 35 m),
    with the blur's radius of rows beyond them, so they are the whole frame's values to the bit.
    """

    def __init__(self, left: np.ndarray, right: np.ndarray, sigma: float, v0: int, v1: int):
        pad = int(np.ceil(4.0 * sigma)) + 1 if sigma > 0 else 0  # OpenCV's kernel radius for a float image
        a, b = max(v0 - pad, 0), min(v1 + pad, np.shape(left)[0])

        def smooth(img: np.ndarray) -> np.ndarray:
            f = np.asarray(img[a:b], np.float32)
            return (cv2.GaussianBlur(f, (0, 0), sigma) if sigma > 0 else f).astype(np.float64)

        self.L, self.R = smooth(left), smooth(right)
        self.G = np.zeros_like(self.R)
        self.G[:, 1:-1] = 0.5 * (self.R[:, 2:] - self.R[:, :-2])
        self.w, self.row0 = self.R.shape[1], a

    def right_at(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """R and its gradient at real columns ``u`` of whole rows ``v``, linear in u.

        By hand, not ``cv2.remap``: OpenCV interpolates with 1/32 px weights, and the
        disparities that matter here are hundredths of a pixel.
        """
        i = np.floor(u).astype(np.intp)
        f = u - i
        flat = (v - self.row0) * self.w + i
        R, G = self.R.ravel(), self.G.ravel()
        return (1.0 - f) * R[flat] + f * R[flat + 1], (1.0 - f) * G[flat] + f * G[flat + 1]


def _first_faces(model: FrontSurfaceModel, D_CT: np.ndarray, r: np.ndarray, o_C: np.ndarray,
                 k_C: np.ndarray) -> np.ndarray:
    """The first face each ray meets with the target at pose ``(D_CT, r)`` (-1: none)."""
    D_TC = D_CT.T
    o_T, d_T = D_TC @ (o_C - r), k_C @ D_TC.T
    return model.rays.intersects_first(np.broadcast_to(o_T, d_T.shape), d_T)


def _pixels(model: FrontSurfaceModel, rig, D_CT: np.ndarray, r: np.ndarray, edge: int):
    """Left pixels whose (2 edge + 1)^2 neighbourhood shows one face at the pose, and that face."""
    roi = model.roi(D_CT, r, rig, margin=edge + 1)
    if roi is None:
        return np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros(0, np.intp)
    u0, v0, u1, v1 = roi
    vv, uu = np.mgrid[v0:v1, u0:u1]
    face = _first_faces(model, D_CT, r, *rig.left_rays_C(uu, vv)).reshape(uu.shape)
    f = face.astype(np.float32)  # face indices < 2^24 are exact in float32
    kernel = np.ones((2 * edge + 1, 2 * edge + 1), np.uint8)
    lo = cv2.erode(f, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=-1.0)
    hi = cv2.dilate(f, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=-1.0)
    keep = ((face >= 0) & (lo == f) & (hi == f)).ravel()
    return uu.ravel()[keep], vv.ravel()[keep], face.ravel()[keep]


class _Views:
    """The chosen left pixels and what no pose changes: their rays in {C}, their faces, their values."""

    def __init__(self, pair: _Pair, model: FrontSurfaceModel, rig, u: np.ndarray, v: np.ndarray,
                 face0: np.ndarray):
        self.pair, self.model, self.u, self.v, self.face0 = pair, model, u, v, face0
        self.fxb = float(rig.fx) * float(rig.baseline)
        self.o_C, self.k_C = rig.left_rays_C(u, v)
        # a pose moves each face's plane once: the planes are worked per face, then gathered
        self.faces, self.face_of = np.unique(face0, return_inverse=True)
        self.n_T, self.p_T = model.face_normals_T[self.faces], model.face_points_T[self.faces]
        self.L = pair.L[v - pair.row0, u]


class _Trial:
    """The residuals at one pose, the pixels that count, and what the Jacobian there reuses."""

    __slots__ = ("res", "ok", "z", "n_C", "nk", "Rv", "Gv")

    def __init__(self, views: _Views, D_CT: np.ndarray, r: np.ndarray, gain: float, offset: float):
        w = views
        same = _first_faces(w.model, D_CT, r, w.o_C, w.k_C) == w.face0
        n_face = w.n_T @ D_CT.T  # the faces' normals in {C}
        c_face = np.einsum("ij,ij->i", n_face, w.p_T @ D_CT.T + (r - w.o_C))  # n . (p - o) in {C}
        self.n_C = n_face[w.face_of]
        self.nk = np.einsum("ij,ij->i", self.n_C, w.k_C)  # the ray's slant on its face (< 0: facing)
        z = c_face[w.face_of] / np.where(same, self.nk, -1.0)
        ok = same & (self.nk < -1e-9) & (z > 0.0)
        self.z = z = np.where(ok, z, 1.0)
        u_r = w.u - w.fxb / z
        ok &= (u_r >= 1.0) & (u_r <= w.pair.w - 3.0)
        self.Rv, self.Gv = w.pair.right_at(np.where(ok, u_r, 1.0), w.v)
        self.res, self.ok = w.L - gain * self.Rv - offset, ok

    def jacobian(self, views: _Views, r: np.ndarray, gain: float) -> np.ndarray:
        """Rows (omega, t, gain, offset): only for a pose that is kept."""
        p = views.o_C + self.z[:, None] * views.k_C
        # a small motion moves the face plane by the point-to-plane row, along the ray by 1 / (n . k)
        dz = plane_rows(p - r, self.n_C) / self.nk[:, None]
        J = np.empty((self.z.size, 8))
        J[:, :6] = (gain * self.Gv * (-views.fxb / self.z**2))[:, None] * dz
        J[:, 6], J[:, 7] = -self.Rv, -1.0
        return J


def refine_direct(left: np.ndarray, right: np.ndarray, model: FrontSurfaceModel, rig, q_TC: np.ndarray,
                  r_CT_C: np.ndarray, config: DirectConfig = DirectConfig()) -> DirectResult:
    """Refine a pose (the ICP fit) by direct alignment of the pair through the model.

    Parameters
    ----------
    left, right : (H, W) ndarray
        The decoded pair.
    model : FrontSurfaceModel
        The target's faces and ray scene.
    rig : StereoRig
        Camera geometry.
    q_TC : (4,) ndarray
        Start quaternion {C}->{T}, scalar-last.
    r_CT_C : (3,) ndarray
        Start position [m].
    config : DirectConfig
        Parameters.

    Returns
    -------
    DirectResult
        ``ok=False`` (and the start pose) when too few pixels show one face, or when the
        refinement would move farther than ``max_move_deg`` / ``max_move_m``.
    """
    q0, r0 = np.asarray(q_TC, float), np.asarray(r_CT_C, float)
    D0 = dcm(q0).T
    u, v, face0 = _pixels(model, rig, D0, r0, config.edge_px)
    if u.size < config.min_pixels:
        return DirectResult(False, f"{u.size} pixels show one face (fewer than {config.min_pixels})", q0.copy(),
                            r0.copy(), int(u.size))
    if u.size > config.max_pixels:
        k = -(-u.size // config.max_pixels)
        u, v, face0 = u[::k], v[::k], face0[::k]
    views = _Views(_Pair(left, right, config.sigma, int(v.min()), int(v.max()) + 1), model, rig, u, v, face0)
    D_CT, r, gain, offset = D0, r0.copy(), 1.0, 0.0
    now = _Trial(views, D_CT, r, gain, offset)
    res, ok, J = now.res, now.ok, now.jacobian(views, r, gain)
    scale = 1.4826 * float(np.median(np.abs(res[ok]))) + 1e-9  # fixed: the cost of every trial is comparable

    def cost(res_: np.ndarray, mask: np.ndarray) -> float:
        return float(np.sum(np.log1p((res_[mask] / (config.robust_k * scale)) ** 2)))

    lam, it = 1e-3, 0
    for it in range(1, config.iterations + 1):
        w = np.where(ok, 1.0 / (1.0 + (res / (config.robust_k * scale)) ** 2), 0.0)
        H, g = (J * w[:, None]).T @ J, (J * w[:, None]).T @ res
        while lam <= 1e4:
            A = H + lam * np.diag(np.diag(H))
            # a tiny ridge: a direction no pixel sees (the gain on a black right image) stays put
            A[np.diag_indices_from(A)] += 1e-12 * max(float(np.trace(H)), 1e-300)
            try:
                step = -np.linalg.solve(A, g)
            except np.linalg.LinAlgError:  # a pose direction no pixel sees (an untextured view)
                return DirectResult(False, "singular normal matrix: the pixels do not fix the pose", q0.copy(),
                                    r0.copy(), int(u.size), it)
            small = np.linalg.norm(step[:3]) < config.step_tol_rad and np.linalg.norm(step[3:6]) < config.step_tol_m
            D_try = Rotation.from_rotvec(step[:3]).as_matrix() @ D_CT
            trial = _Trial(views, D_try, r + step[3:6], gain + step[6], offset + step[7])
            both = trial.ok & ok
            if cost(trial.res, both) <= cost(res, both):
                D_CT, r, gain, offset = D_try, r + step[3:6], gain + step[6], offset + step[7]
                res, ok, J = trial.res, trial.ok, trial.jacobian(views, r, gain)
                lam = max(lam / 3.0, 1e-6)
                break
            if small:  # even a step this small does not lower the cost: at the minimum
                break
            # past the first step the cost often has its minimum within a tenth of the Gauss-Newton
            # step (the noise floor): shrink fast, each trial re-casts every ray (x 0.5, 0.1, 0.01)
            lam = max(lam * 10.0, 1.0)
        if lam > 1e4 or small:
            break
    moved = float(np.degrees(np.linalg.norm(Rotation.from_matrix(D_CT @ D0.T).as_rotvec())))
    if moved > config.max_move_deg or np.linalg.norm(r - r0) > config.max_move_m:
        return DirectResult(False, f"moved {moved:.1f} deg, {np.linalg.norm(r - r0):.2f} m from the start",
                            q0.copy(), r0.copy(), int(u.size), it)
    return DirectResult(True, "converged", quat(D_CT.T), r, int(np.count_nonzero(ok)), it)
