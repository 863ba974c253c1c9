"""The surface texture baked once per target: fBm value and gradient on planar charts.

The shader's texture (:func:`rpo.renderer.noise.fbm`: albedo mottling and
wrinkled normals) is a fixed function of the surface point in {T}. Evaluated
per pixel it was most of the shading cost (3 octaves of 8 hashed lattice
corners). Here it is sampled once, at start-up, on a square grid in the plane
of each group of coplanar faces of one material (a *chart*: one per box side
of the default target), and the shader reads it back by bilinear
interpolation of the value and the gradient along the chart (:func:`bake`;
its normal part never mattered: the shader tilts normals by the tangential one). The grid
has :data:`TEXELS_PER_CELL` texels across the finest octave's lattice cell:
the interpolated texture differs from the exact one by a few per cent of its
amplitude (``tests/renderer/test_texture.py``), far below what the 8-bit
images resolve after the sensor noise. A mesh whose charts would exceed
:data:`MAX_TEXELS` together (a large mesh file) gets coarser texels. The texels are kept in the per-user cache
(:func:`cached_bake`, beside numba's), so only a new target or a new kernel
pays the bake (about 1.7 s CPU for the default target's 2.3 million texels).
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rpo.renderer._jit import cache_dir, kernels
from rpo.renderer import noise
from rpo.renderer.noise import fbm

#: Texels across the finest octave's lattice cell (octave 3: 4x the material's frequency).
TEXELS_PER_CELL = 8
#: Octaves of the shader's fBm (the finest lattice is ``2**(OCTAVES-1)`` x the base frequency).
OCTAVES = 3
_CHUNK = 1 << 18  # texels sampled at a time
#: Largest number of texels of all charts together (128 MiB); beyond it the texels are coarser.
MAX_TEXELS = 8_000_000


@dataclass(frozen=True)
class BakedTexture:
    """The baked charts of one target, as the shader reads them.

    Attributes
    ----------
    face_chart : (F,) int32 ndarray
        Chart of each face.
    charts : (C, 13) float64 ndarray
        Per chart: origin in {T} [m] (texel (0, 0)), the two in-plane unit
        axes, texels per metre, then ``nu``, ``nv`` (texels per row and
        column) and the offset of its first texel in ``texels``.
    texels : (N, 3) int16 ndarray
        fBm value and gradient along the two axes (units of 1/frequency), in
        steps of ``kernels.TEXEL_VALUE`` and ``kernels.TEXEL_GRADIENT``, row
        ``v`` of a chart after row ``v - 1``.
    """

    face_chart: np.ndarray
    charts: np.ndarray
    texels: np.ndarray


def _plane_groups(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray,
                  material: np.ndarray) -> dict[tuple, list[int]]:
    """Face indices grouped by material and plane (normal and offset to 1 um)."""
    groups: dict[tuple, list[int]] = {}
    offsets = np.einsum("ij,ij->i", normals, vertices[faces[:, 0]])
    keys = np.round(np.column_stack([normals, offsets]) * 1e6).astype(np.int64)
    for f in range(len(faces)):
        groups.setdefault((int(material[f]), *keys[f].tolist()), []).append(f)
    return groups


def _chart(vertices: np.ndarray, n: np.ndarray, h: float) -> tuple[np.ndarray, int, int, np.ndarray]:
    """Origin, texel counts and in-plane axes of a chart holding ``vertices`` (one texel margin)."""
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    u, v = vertices @ e1, vertices @ e2
    # the plane's point nearest the origin (mean over the vertices: they lie in it to round-off)
    base = n * float(np.mean(vertices @ n))
    origin = base + (u.min() - h) * e1 + (v.min() - h) * e2
    nu = int(np.ceil((u.max() - u.min()) / h)) + 3
    nv = int(np.ceil((v.max() - v.min()) / h)) + 3
    return origin, nu, nv, np.array([e1, e2])


def bake(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, material: np.ndarray,
         table: np.ndarray, texels: np.ndarray | None = None) -> BakedTexture:
    """Sample the shader's fBm on a chart per coplanar face group.

    Parameters
    ----------
    vertices : (V, 3) ndarray
        Mesh vertices in {T} [m].
    faces : (F, 3) int ndarray
        Vertex indices per face.
    normals : (F, 3) ndarray
        Unit face normals in {T}.
    material : (F,) int ndarray
        Surface id per face (row of ``table``).
    table : (M, 6) ndarray
        :data:`rpo.renderer.materials.TABLE` (column 5: fBm frequency [1/m]).
    texels : (N, 3) int16 ndarray, optional
        Texels of an earlier bake of the same inputs (:func:`cached_bake`):
        used as they are when their shape fits the charts, else baked afresh.

    Returns
    -------
    BakedTexture
    """
    groups = list(_plane_groups(vertices, faces, normals, material).items())
    coarse = 1.0
    for _ in range(2):  # a second pass with coarser texels where a large mesh would exceed MAX_TEXELS
        face_chart = np.full(len(faces), -1, np.int32)
        charts, mats, total = [], [], 0
        for (m, *_), group in groups:
            h = coarse / (table[m, 5] * 2 ** (OCTAVES - 1) * TEXELS_PER_CELL)  # texel spacing [m]
            origin, nu, nv, axes = _chart(vertices[faces[group]].reshape(-1, 3), normals[group[0]], h)
            face_chart[group] = len(charts)
            charts.append(np.concatenate([origin, axes[0], axes[1], [1.0 / h, nu, nv, total]]))
            mats.append(m)
            total += nu * nv
        if total <= MAX_TEXELS:
            break
        coarse *= 1.05 * np.sqrt(total / MAX_TEXELS)
    charts = np.array(charts, np.float64).reshape(-1, 13)
    if texels is None or texels.shape != (total, 3) or texels.dtype != np.int16:
        texels = _sample(charts, mats, table, total)
    return BakedTexture(face_chart, charts, texels)


def _sample(charts: np.ndarray, mats: list[int], table: np.ndarray, total: int) -> np.ndarray:
    """The fBm at every texel of ``charts``, as int16 value and gradient along the chart's axes."""
    k = kernels()
    texels = np.empty((total, 3), np.int16)
    unit = np.array([k.TEXEL_VALUE, k.TEXEL_GRADIENT, k.TEXEL_GRADIENT])
    for ch, m in zip(charts, mats):
        o, e1, e2, h, nu, nv, off = ch[:3], ch[3:6], ch[6:9], 1.0 / ch[9], int(ch[10]), int(ch[11]), int(ch[12])
        rows = max(1, _CHUNK // nu)  # a few rows at a time: bounded temporaries
        for v0 in range(0, nv, rows):
            iv, iu = np.divmod(np.arange(v0 * nu, min(nv, v0 + rows) * nu), nu)
            p = o + (h * iu)[:, None] * e1 + (h * iv)[:, None] * e2
            val, grad = fbm(p, table[m, 5], OCTAVES, m * 16 + 1)
            exact = np.column_stack([val, grad @ e1, grad @ e2])
            texels[off + v0 * nu: off + v0 * nu + len(p)] = np.rint(exact / unit)
    return texels


def cached_bake(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, material: np.ndarray,
                table: np.ndarray) -> BakedTexture:
    """:func:`bake`, with the texels read from / written to ``<cache_dir>/textures/``.

    Parameters and result as :func:`bake`. The file is keyed on the mesh,
    the table, the grid constants and the source of the noise, of this
    module and of the kernels, so a changed noise function never reads
    stale texels; an unwritable cache only costs the bake.
    """
    arrays = [np.ascontiguousarray(a) for a in (vertices, faces, normals, material, table)]
    # the code that makes the texels: the noise, this module, the kernels' units (in their name's hash)
    h = hashlib.sha256(kernels().__name__.encode() + repr((TEXELS_PER_CELL, OCTAVES, MAX_TEXELS)).encode())
    for module in (noise, sys.modules[__name__]):
        h.update(Path(module.__file__).read_bytes())
    for a in arrays:
        h.update(repr((a.dtype.str, a.shape)).encode() + a.tobytes())
    path = cache_dir() / "textures" / f"{h.hexdigest()[:24]}.npy"
    try:
        texels = np.load(path)
    except (OSError, ValueError):
        texels = None
    baked = bake(*arrays, texels=texels)
    if baked.texels is not texels:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
            with os.fdopen(fd, "wb") as fh:
                np.save(fh, baked.texels)
            os.replace(tmp, path)  # atomic: two FMUs may start at once
        except OSError:
            pass
    return baked
