"""The target satellite model in its body frame {T}: one source of truth.

The renderer draws :attr:`TargetModel.mesh` and the vision estimator matches
stereo points against :meth:`TargetModel.sample_points` of the same mesh; both
import it from here, below them.

Default target (:func:`default_target`), the paper's lab model x10, in {T}
(origin = centre of mass = bus centre) [m]:

* bus 3.0 (X) x 2.5 (Y) x 2.0 (Z), gold MLI, centred at the origin;
* solar paddle 2.0 (X) x 4.0 (Z) x 0.05 on a 0.6 m boom along +X_T, inner
  edge at x = 2.1, turned 30 deg about the boom axis X_T (so its depth varies
  across the image);
* radar antenna 3.2 (X) x 1.5 x 0.1 on a 0.4 m mast on the +Z_T face,
  tilted 40 deg about X_T toward +Y_T (white, matte);
* the default view is from ``[0, 18, 0]`` in {T} looking along -Y_T: the
  +Y_T bus face (3.0 x 2.0), the paddle to one side and the antenna above.

Each face carries a surface id (:mod:`rpo.blocks.scene.surfaces`); each named
part knows its face indices (:attr:`TargetModel.part_faces`).

The boxes are built by :mod:`rpo.blocks.scene.mesh` in numpy, with trimesh's
arithmetic: trimesh (about 1.4 s to import) is imported only to read a mesh
file (issue 13, start-up).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import ParameterError, RpoError
from rpo.blocks.scene import surfaces as surf
from rpo.blocks.scene.mesh import TriangleMesh, as_triangle_mesh, box_mesh, concatenate, with_cross_normals
from rpo.blocks.scene.sampling import sample_surface


class MeshFileError(RpoError, ValueError):
    """A target mesh file is missing, unreadable or holds no triangles."""


@dataclass(frozen=True)
class PartSpec:
    """One box of the target, in {T}.

    Parameters
    ----------
    name : str
        Part name (``bus``, ``paddle``...).
    size : (3,) tuple of float
        Box edge lengths along the part's own axes [m].
    centre_T : (3,) tuple of float
        Box centre in {T} [m].
    rotvec_T : (3,) tuple of float
        Rotation vector of the part's axes relative to {T} [rad].
    material : int
        Surface id (:mod:`rpo.blocks.scene.surfaces`).
    """

    name: str
    size: tuple[float, float, float]
    centre_T: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotvec_T: tuple[float, float, float] = (0.0, 0.0, 0.0)
    material: int = surf.MLI_GOLD


def _paddle_parts() -> list[PartSpec]:
    tilt = np.radians(30.0)
    return [
        PartSpec("boom", (0.6, 0.12, 0.12), (1.8, 0.0, 0.0), material=surf.MATTE_GREY),
        PartSpec("paddle", (2.0, 0.05, 4.0), (3.1, 0.0, 0.0), (tilt, 0.0, 0.0), surf.SOLAR_CELL),
    ]


def _antenna_parts() -> list[PartSpec]:
    tilt = np.radians(40.0)
    # plate tilted about X_T so that its normal leans toward +Y_T (the default view)
    return [
        PartSpec("mast", (0.15, 0.15, 0.4), (0.0, 0.0, 1.2), material=surf.MATTE_GREY),
        PartSpec("antenna", (3.2, 1.5, 0.1), (0.0, 0.0, 1.4 + 0.75 * np.sin(tilt)), (-tilt, 0.0, 0.0),
                 surf.WHITE_MATTE),
    ]


DEFAULT_PARTS: tuple[PartSpec, ...] = (
    PartSpec("bus", (3.0, 2.5, 2.0), material=surf.MLI_GOLD),
    *_paddle_parts(),
    *_antenna_parts(),
)


class TargetModel:
    """A triangle mesh in {T} [m] with one material id per face.

    Parameters
    ----------
    mesh : TriangleMesh or trimesh.Trimesh
        The surface in {T} [m] (copied into a :class:`TriangleMesh`).
    face_material : (n_faces,) int ndarray, optional
        Surface id per face; default all :data:`rpo.blocks.scene.surfaces.MLI_GOLD`.
    name : str
        For messages and docs.
    part_faces : dict of str to int ndarray, optional
        Face indices of each named part (built targets).
    """

    def __init__(self, mesh: Any, face_material: np.ndarray | None = None, name: str = "target",
                 part_faces: dict[str, np.ndarray] | None = None):
        if not all(hasattr(mesh, a) for a in ("vertices", "faces", "face_normals")) or len(mesh.faces) == 0:
            raise MeshFileError(f"target {name!r}: not a triangle mesh with faces")
        # normals from the cross products, as trimesh's copy gave them before (same bits)
        self.mesh: TriangleMesh = with_cross_normals(as_triangle_mesh(mesh))
        self.name = name
        self.part_faces = dict(part_faces or {})
        n = len(self.mesh.faces)
        fm = np.full(n, surf.MLI_GOLD, dtype=np.int32) if face_material is None else np.asarray(face_material)
        if fm.shape != (n,):
            raise ParameterError(f"target {name!r}: face_material has shape {fm.shape}, expected ({n},)")
        self.face_material = fm.astype(np.int32)
        # float arrays the rasteriser wants, computed once
        self.vertices = np.ascontiguousarray(self.mesh.vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(self.mesh.faces, dtype=np.int32)
        self.face_normals = np.ascontiguousarray(self.mesh.face_normals, dtype=np.float64)

    @property
    def radius(self) -> float:
        """Radius of the sphere about the {T} origin holding every vertex [m]."""
        return float(np.linalg.norm(self.vertices, axis=1).max())

    def sample_points(self, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Area-uniform random points on the surface.

        Parameters
        ----------
        n : int
            Number of points.
        seed : int
            Seed of the sampling (deterministic).

        Returns
        -------
        points_T : (n, 3) ndarray
            Points in {T} [m].
        normals_T : (n, 3) ndarray
            Outward unit face normals at the points, in {T}.
        """
        return sample_surface(self.mesh, n, seed)

    def part_centre(self, name: str) -> np.ndarray:
        """Area-weighted centroid of the part ``name`` (built targets) [m]."""
        if name not in self.part_faces:
            raise KeyError(f"target {self.name!r} has no part {name!r}")
        idx = self.part_faces[name]
        w = self.mesh.area_faces[idx]
        return (self.mesh.triangles_center[idx] * w[:, None]).sum(axis=0) / w.sum()


def _box_transform(p: PartSpec) -> np.ndarray:
    """(4, 4) homogeneous transform of a part's box into {T}."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(p.rotvec_T).as_matrix()
    T[:3, 3] = p.centre_T
    return T


def build_target(parts: tuple[PartSpec, ...] | list[PartSpec], name: str = "spec") -> TargetModel:
    """A target made of boxes (:class:`PartSpec`), in {T}.

    Parameters
    ----------
    parts : sequence of PartSpec
        The boxes; their faces keep the order given, part by part.
    name : str
        For messages and docs.

    Returns
    -------
    TargetModel
        The concatenated boxes, with a surface id per face and the face
        indices of each part in :attr:`TargetModel.part_faces`.

    Raises
    ------
    ParameterError
        A part has an edge length <= 0.
    """
    meshes, materials, part_faces, start = [], [], {}, 0
    for p in parts:
        if min(p.size) <= 0:
            raise ParameterError(f"target part {p.name!r}: sizes must be > 0, got {p.size}")
        box = box_mesh(p.size, _box_transform(p))
        meshes.append(box)
        materials.append(np.full(len(box.faces), p.material, dtype=np.int32))
        part_faces[p.name] = np.arange(start, start + len(box.faces))
        start += len(box.faces)
    # concatenate keeps each box closed; the boxes may touch (boom into bus), which is harmless
    mesh = concatenate(meshes)
    return TargetModel(mesh, np.concatenate(materials), name=name, part_faces=part_faces)


def default_target() -> TargetModel:
    """The paper's satellite at orbit scale (module docstring)."""
    return build_target(DEFAULT_PARTS, name="default")


def load_target(path: str | Path, scale: float = 1.0, material: int = surf.MLI_GOLD) -> TargetModel:
    """Load a target from a mesh file (OBJ, STL, GLB, PLY... through trimesh).

    Parameters
    ----------
    path : str or Path
        Mesh file; its coordinates are taken as {T} (origin = centre of mass).
    scale : float
        Factor from file units to metres (e.g. 0.001 for millimetres), > 0.
    material : int
        Surface id given to every face.

    Raises
    ------
    MeshFileError
        The file is missing, unreadable or holds no triangles.
    ParameterError
        ``scale`` is not > 0.
    """
    path = Path(path)
    if not (np.isfinite(scale) and scale > 0):
        raise ParameterError(f"target mesh {path}: scale must be > 0, got {scale!r}")
    if not path.is_file():
        what = "is a folder, not a mesh file" if path.is_dir() else "not found"
        raise MeshFileError(f"target mesh file {what}: {path}")
    import trimesh  # noqa: PLC0415 - 1.4 s of import, paid only by who loads a file

    try:
        loaded = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many types for a bad file
        reason = (str(exc).strip() or type(exc).__name__).splitlines()[0]  # one line, whatever trimesh says
        raise MeshFileError(f"target mesh file {path} could not be read as a mesh: {reason}") from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshFileError(f"target mesh file {path} holds no triangles")
    mesh = loaded.copy()
    mesh.apply_scale(scale)
    return TargetModel(mesh, np.full(len(mesh.faces), material, dtype=np.int32), name=path.name)


def target_from_spec(spec: str, scale: float = 1.0) -> TargetModel:
    """The target of a String parameter: ``""`` = default, else a mesh path.

    Parameters
    ----------
    spec : str
        ``""`` or ``"default"`` for :func:`default_target`, else a mesh file
        path for :func:`load_target`.
    scale : float
        Factor from file units to metres (mesh files only), > 0.

    Returns
    -------
    TargetModel
        The target in {T} [m].
    """
    spec = (spec or "").strip()
    return default_target() if spec in ("", "default") else load_target(spec, scale)
