"""The baked texture reads back the fBm it replaced, and its disk cache is safe.

Reference: the exact fBm (:func:`rpo.renderer.noise.fbm`, what the shader
evaluated per pixel before the bake) at random points of every face of the
default target, against the shader's own bilinear lookup (``kernels._texel``).
The noise itself: its analytic gradient against finite differences.
"""

import numpy as np
import pytest

from rpo.blocks.scene.target import default_target
from rpo.renderer import texture
from rpo.renderer._jit import kernels
from rpo.renderer.materials import TABLE
from rpo.renderer.noise import fbm

K = kernels()


@pytest.fixture(scope="module")
def target():
    return default_target()


def _args(t):
    return t.vertices, t.faces, t.face_normals, t.face_material, TABLE


def _errors(t, baked, per_face=40, seed=3):
    """(baked - exact, exact) fBm value and tangential gradient at random points of each face."""
    rng = np.random.default_rng(seed)
    rows = []
    for f in range(len(t.faces)):
        m = int(t.face_material[f])
        for w in rng.dirichlet([1.0, 1.0, 1.0], per_face):
            p = w @ t.vertices[t.faces[f]]
            val, grad = fbm(p[None, :], TABLE[m, 5], texture.OCTAVES, m * 16 + 1)
            exact = np.r_[val, grad[0]]
            n = t.face_normals[f]
            exact[1:] -= (exact[1:] @ n) * n  # the shader uses the tangential gradient only
            got = np.array(K._texel(p[0], p[1], p[2], baked.charts, baked.face_chart[f], baked.texels))
            rows.append(np.r_[got - exact, exact])
    rows = np.array(rows)
    return rows[:, :4], rows[:, 4:]


def test_baked_texture_matches_the_exact_fbm(target):
    baked = texture.bake(*_args(target))
    assert np.all(baked.face_chart >= 0)
    assert len(baked.charts) == 30  # one per box side: 5 boxes x 6 sides, coplanar triangles share a chart
    err, exact = _errors(target, baked)
    rms_err, rms = np.sqrt((err ** 2).mean(axis=0)), np.sqrt((exact ** 2).mean(axis=0))
    # bilinear over 8 texels per finest lattice cell: measured 0.3 % (value) and 1.5 % (gradient) of the
    # signal's RMS; a chart on the wrong axes or offset gives errors as large as the signal
    assert np.all(rms_err[:1] < 0.01 * rms[:1]) and np.all(rms_err[1:] < 0.04 * rms[1:])
    assert np.abs(err[:, 0]).max() < 0.03 and np.abs(err[:, 1:]).max() < 0.5


def test_too_many_texels_makes_them_coarser_not_missing(target, monkeypatch):
    monkeypatch.setattr(texture, "MAX_TEXELS", 200_000)
    baked = texture.bake(*_args(target))
    assert np.all(baked.face_chart >= 0) and len(baked.texels) <= 200_000
    err, exact = _errors(target, baked, per_face=10)
    assert np.sqrt((err[:, 1:] ** 2).mean()) < 0.3 * np.sqrt((exact[:, 1:] ** 2).mean())  # coarser, still it


def test_cached_bake_reads_its_file_back(target, tmp_path, monkeypatch):
    monkeypatch.setenv("RPO_CACHE_DIR", str(tmp_path))
    first = texture.cached_bake(*_args(target))
    (path,) = (tmp_path / "textures").glob("*.npy")
    monkeypatch.setattr(texture, "_sample", lambda *a: pytest.fail("baked again despite the cache file"))
    again = texture.cached_bake(*_args(target))
    assert np.array_equal(again.texels, first.texels) and np.array_equal(again.charts, first.charts)
    monkeypatch.undo()
    monkeypatch.setenv("RPO_CACHE_DIR", str(tmp_path))
    np.save(path, np.zeros((3, 4), np.float32))  # a stale or foreign file of the wrong shape: baked afresh
    assert np.array_equal(texture.cached_bake(*_args(target)).texels, first.texels)


def test_cache_key_follows_the_table(target, tmp_path, monkeypatch):
    monkeypatch.setenv("RPO_CACHE_DIR", str(tmp_path))
    texture.cached_bake(*_args(target))
    table = TABLE.copy()
    table[0, 5] *= 1.5  # another MLI frequency: other texels, never the cached ones
    other = texture.cached_bake(target.vertices, target.faces, target.face_normals, target.face_material, table)
    assert len(list((tmp_path / "textures").glob("*.npy"))) == 2
    fresh = texture.bake(target.vertices, target.faces, target.face_normals, target.face_material, table)
    assert np.array_equal(other.texels, fresh.texels)


def test_noise_gradient_is_the_derivative_of_its_value():
    rng = np.random.default_rng(5)
    p, freq, eps = rng.uniform(-4.0, 4.0, (500, 3)), 6.0, 1e-6
    val, grad = fbm(p, freq, 3, 1)
    assert np.abs(val).max() <= 1.75 and val.std() > 0.2  # amplitudes 1 + 1/2 + 1/4; not flat
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = eps
        numeric = (fbm(p + step, freq, 3, 1)[0] - fbm(p - step, freq, 3, 1)[0]) / (2 * eps)
        # the gradient is in units of 1/freq; central differences of a C1 function: ~1e-6 relative
        np.testing.assert_allclose(grad[:, axis], numeric / freq, atol=1e-4 * np.abs(grad).max())
