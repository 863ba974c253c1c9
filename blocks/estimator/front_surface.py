"""Front-surface model: the part of the target model the stereo rig can see.

Terui §2.5: at the predicted pose (from the EKF), only the "viewable" part of
the model point set corresponds to the measured stereo points; ICP matches
against that part (the front-surface model), which avoids the wrong minima of
matching measured points against the hidden back of the target.

Done in three steps on dense surface samples drawn once
(:class:`FrontSurfaceModel`):

1. back faces removed: the outward normal must face the camera,
   ``n . (X - c) < 0`` for the camera centre c;
2. field of view: the point projects inside the image(s), in front of the rig;
3. occlusion removed by exact ray tests (embree through
   :class:`rpo.blocks.scene.raycast.FirstHit`, trimesh's arithmetic, built
   once): a sample is hidden if the ray from the camera hits the mesh
   before reaching it. Rays are cast only for a random batch of candidates
   (about twice the requested number), not for every sample.

With ``both_cameras`` (default) a point must pass 1-3 for the left and the
right camera, as a stereo match needs both views.

Pose convention: ``p_C = r_CT_C + D_CT X_T``, ``D_CT = dcm(q_TC).T``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rpo.blocks.frames import dcm
from rpo.blocks.scene.mesh import TriangleMesh, as_triangle_mesh
from rpo.blocks.scene.raycast import FirstHit
from rpo.blocks.scene.sampling import sample_surface

__all__ = ["FrontSurface", "FrontSurfaceModel", "front_surface"]


@dataclass(frozen=True)
class FrontSurface:
    """Visible model points at one pose.

    Attributes
    ----------
    points_T : (m, 3) ndarray
        Visible model surface points in {T} [m].
    normals_T : (m, 3) ndarray
        Their outward unit normals in {T}.
    roi : tuple of 4 int or None
        Left-image box ``(u0, v0, u1, v1)`` [px] (half-open) holding the
        projection of the whole model plus a margin, clipped to the image;
        None if the model is (partly) behind the rig or wholly outside.
    """

    points_T: np.ndarray
    normals_T: np.ndarray
    roi: tuple[int, int, int, int] | None

    @property
    def n_points(self) -> int:
        """Number of visible model points returned."""
        return int(self.points_T.shape[0])


def _mesh_of(model: Any) -> TriangleMesh:
    return as_triangle_mesh(model.mesh if hasattr(model, "mesh") else model)


class FrontSurfaceModel:
    """Dense model samples and a ray intersector, prepared once.

    Parameters
    ----------
    model : TargetModel or trimesh.Trimesh
        The target in {T} [m] (``rpo.blocks.scene.TargetModel``, the mesh the
        renderer draws, or a bare mesh); sampled by
        :func:`rpo.blocks.scene.sampling.sample_surface`.
    n_samples : int
        Number of area-uniform surface samples drawn once.
    seed : int
        Seed of the sampling.
    """

    def __init__(self, model: Any, n_samples: int = 30000, seed: int = 0):
        self.mesh = _mesh_of(model)
        pts, nrm = sample_surface(self.mesh, n_samples, seed)
        self.points_T = np.ascontiguousarray(pts, dtype=float)
        self.normals_T = np.ascontiguousarray(nrm, dtype=float)
        self.vertices_T = np.asarray(self.mesh.vertices, dtype=float)
        self.radius = float(np.linalg.norm(self.vertices_T, axis=1).max())  # [m] farthest vertex from the {T} origin
        # n . (X - c) < 0  <=>  n . c > n . X: n . X once, so each pose costs one (m, 3) @ (3,)
        self._nX = np.einsum("ij,ij->i", self.normals_T, self.points_T)
        # each face's plane (a vertex and the unit normal, {T}) and the first-hit ray scene: the
        # occlusion test here and the direct stereo refinement (rpo.blocks.estimator.direct) share them
        self.face_points_T = np.asarray(self.mesh.triangles[:, 0, :], dtype=float)
        self.face_normals_T = np.asarray(self.mesh.face_normals, dtype=float)
        self.rays = FirstHit(self.mesh)  # trimesh's embree query without importing trimesh (issue 13)
        self._eps = 1e-6 * float(self.mesh.scale) + 1e-4  # [m] tolerance of "hit before the sample"

    def _camera_centres_T(self, D_TC: np.ndarray, r_CT_C: np.ndarray, rig: Any, both: bool) -> list[np.ndarray]:
        D_KC = np.asarray(rig.D_KC, dtype=float)
        xs = (-0.5, 0.5) if both else (-0.5,)
        return [D_TC @ (D_KC.T @ np.array([s * rig.baseline, 0.0, 0.0]) - r_CT_C) for s in xs]

    def _in_view(self, X_T: np.ndarray, D_CT: np.ndarray, r_CT_C: np.ndarray, rig: Any, both: bool,
                 margin: float = 0.0, z_min: float = 1e-6) -> np.ndarray:
        """Points in front of the camera(s) that project inside the image, ``margin`` px in from its edges."""
        p_K = (X_T @ D_CT.T + r_CT_C) @ np.asarray(rig.D_KC, dtype=float).T
        z = p_K[:, 2]
        ok = z > z_min
        zs = np.where(ok, z, 1.0)
        lo = -0.5 + margin
        v = rig.fy * p_K[:, 1] / zs + rig.cy
        ok &= (v >= lo) & (v <= rig.height - 0.5 - margin)
        for s in (-0.5, 0.5) if both else (-0.5,):
            u = rig.fx * (p_K[:, 0] - s * rig.baseline) / zs + rig.cx
            ok &= (u >= lo) & (u <= rig.width - 0.5 - margin)
        return ok

    def _wholly_in_view(self, D_CT: np.ndarray, r_CT_C: np.ndarray, rig: Any, both: bool) -> bool:
        """Whether every point of the mesh projects inside the image: then no sample needs the test.

        A pinhole camera maps a triangle in front of it onto the triangle of
        its projected vertices, and the image is convex: when every vertex is
        1 mm or more in front and projects 1 px or more inside the edges, so
        does every sample (the samples' rounding is ~1e-13 px). Checking the
        mesh's few vertices instead of ~15 000 samples gives the same
        candidates (``tests/blocks/estimator/test_front_surface.py``).
        """
        return bool(self._in_view(self.vertices_T, D_CT, r_CT_C, rig, both, margin=1.0, z_min=1e-3).all())

    def _unoccluded(self, X_T: np.ndarray, centres: list[np.ndarray]) -> np.ndarray:
        """Candidates seen from every camera centre: no mesh hit nearer than the candidate.

        One first-hit query for all cameras' rays (``intersects_first``: the
        triangle only), the hit distance from that triangle's plane in double
        precision, as trimesh's ``intersects_id(return_locations=True)`` does;
        that call costs ~4x the ray casting itself in bookkeeping (measured
        2.2 ms vs 0.5 ms for 2000 rays).
        """
        m = len(X_T)
        c = np.repeat(np.asarray(centres, dtype=float), m, axis=0)  # (k m, 3)
        d = np.tile(X_T, (len(centres), 1)) - c
        dist = np.linalg.norm(d, axis=1)
        d = d / dist[:, None]
        tri = np.asarray(self.rays.intersects_first(c, d))
        hit = np.full(len(d), np.inf)
        ray = np.flatnonzero(tri >= 0)
        n = self.face_normals_T[tri[ray]]
        along = np.einsum("ij,ij->i", d[ray], n)
        ok = np.abs(along) > 1e-5  # trimesh's planes_lines: a ray in the face's plane is no hit
        ray, n, along = ray[ok], n[ok], along[ok]
        hit[ray] = np.abs(np.einsum("ij,ij->i", self.face_points_T[tri[ray]] - c[ray], n) / along)
        return np.all((hit >= dist - self._eps).reshape(len(centres), m), axis=0)

    def roi(self, D_CT: np.ndarray, r_CT_C: np.ndarray, rig: Any, margin: int = 16) -> tuple[int, int, int, int] | None:
        """Left-image box of the projected model vertices plus a margin [px]."""
        p_K = (self.vertices_T @ D_CT.T + r_CT_C) @ np.asarray(rig.D_KC, dtype=float).T
        if np.any(p_K[:, 2] <= 1e-6):
            return None
        u = rig.fx * (p_K[:, 0] + 0.5 * rig.baseline) / p_K[:, 2] + rig.cx
        v = rig.fy * p_K[:, 1] / p_K[:, 2] + rig.cy
        u0, u1 = max(int(np.floor(u.min())) - margin, 0), min(int(np.ceil(u.max())) + margin + 1, int(rig.width))
        v0, v1 = max(int(np.floor(v.min())) - margin, 0), min(int(np.ceil(v.max())) + margin + 1, int(rig.height))
        if u1 <= u0 or v1 <= v0:
            return None
        return (u0, v0, u1, v1)

    def visible(self, q_TC: np.ndarray, r_CT_C: np.ndarray, rig: Any, n_points: int = 1000, seed: int = 0,
                both_cameras: bool = True, roi_margin: int = 16) -> FrontSurface:
        """Front-surface model at a (predicted) pose.

        Parameters
        ----------
        q_TC : (4,) ndarray
            Quaternion {C} -> {T}, scalar-last.
        r_CT_C : (3,) ndarray
            Chaser -> target position in {C} [m].
        rig : StereoRig
            Camera geometry (``rpo.blocks.scene.StereoRig``).
        n_points : int
            Number of visible points wanted (fewer if fewer are visible).
        seed : int
            Seed of the random choice among the visible samples.
        both_cameras : bool
            Require visibility from both cameras (else the left one only).
        roi_margin : int
            Margin of the returned ROI [px].

        Returns
        -------
        FrontSurface
            Visible points and normals in {T} and the predicted ROI.

        References
        ----------
        Terui, §2.5 ("front surface model").
        """
        D_TC = dcm(q_TC)
        D_CT = D_TC.T
        r = np.asarray(r_CT_C, dtype=float)
        centres = self._camera_centres_T(D_TC, r, rig, both_cameras)
        X, N = self.points_T, self.normals_T
        front = np.ones(len(X), bool)
        for c in centres:
            front &= N @ c > self._nX
        cand = np.flatnonzero(front)
        if not self._wholly_in_view(D_CT, r, rig, both_cameras):
            cand = cand[self._in_view(X[cand], D_CT, r, rig, both_cameras)]
        cand = np.random.default_rng(seed).permutation(cand)
        chosen: list[np.ndarray] = []
        n_have, start = 0, 0
        while n_have < n_points and start < len(cand):
            # The first unoccluded candidates in the drawn order, whatever the batches: each ray is
            # cast on its own. 85-90 % of the candidates are unoccluded in a typical view, so a
            # batch of 1.25 x what is missing (at the yield seen so far) casts few rays in vain.
            seen_yield = n_have / start if start else 1.0
            batch = int(1.25 * (n_points - n_have) / max(seen_yield, 0.05)) + 64
            idx = cand[start:start + batch]
            ok = self._unoccluded(X[idx], centres)
            chosen.append(idx[ok][: n_points - n_have])
            n_have += len(chosen[-1])
            start += batch
        sel = np.sort(np.concatenate(chosen)) if chosen else np.zeros(0, dtype=np.intp)
        return FrontSurface(X[sel].copy(), N[sel].copy(), self.roi(D_CT, r, rig, roi_margin))


def front_surface(model: Any, q_TC: np.ndarray, r_CT_C: np.ndarray, rig: Any, n_points: int = 1000,
                  seed: int = 0) -> FrontSurface:
    """Front-surface model in one call (prepares the samples every time).

    Parameters
    ----------
    model : TargetModel or trimesh.Trimesh
        Target in {T} [m].
    q_TC : (4,) ndarray
        Quaternion {C} -> {T}, scalar-last.
    r_CT_C : (3,) ndarray
        Chaser -> target position in {C} [m].
    rig : StereoRig
        Camera geometry.
    n_points : int
        Number of visible points wanted.
    seed : int
        Seed of the sampling and of the choice.

    Returns
    -------
    FrontSurface
        See :meth:`FrontSurfaceModel.visible`; for repeated calls keep a
        :class:`FrontSurfaceModel` instead.
    """
    return FrontSurfaceModel(model, seed=seed).visible(q_TC, r_CT_C, rig, n_points, seed)
