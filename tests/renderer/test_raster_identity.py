"""The fast rasteriser gives the images of a plain z-buffer, bit for bit.

The numba rasteriser clears only where its previous frame drew, scans each
triangle row over the columns its edges allow (not its whole bounding box),
bands only the rows the target covers, keeps the shadow map's float32
heights in a float64 buffer and hands its rows out in chunks. None of that
may change a pixel. The reference here is the plain algorithm in numpy:
every pixel of each face's bounding box tested with the same expressions,
faces drawn in order, a fresh buffer per frame, the shadow lookup written
out per pixel. Both feed the same shader and sensor, so the images must be
equal (``np.array_equal``), not close.
"""

import numba
import numpy as np
import pytest

from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.lighting import Lighting
from rpo.renderer.render import Renderer

Q0 = np.array([0.05, 0.1, 0.02, 0.99]) / np.linalg.norm([0.05, 0.1, 0.02, 0.99])
#: (r_CT_C [m], q_TC, sun_C): lit and backlit, near and far, off-centre, eclipse, behind.
POSES = {
    "lit_far": ([0.0, -18.0, 0.0], Q0, [0.3, 1.0, 0.5]),
    "lit_near": ([0.3, -4.0, 0.2], [0.2, -0.1, 0.3, 0.93], [0.5, 0.8, -0.3]),
    "backlit_far": ([0.0, -18.0, 0.0], Q0, [0.2, -1.0, 0.1]),
    "backlit_near": ([0.0, -5.0, 0.5], [0.0, 0.38, 0.0, 0.92], [-0.1, -1.0, 0.2]),
    "offcentre": ([3.5, -15.0, -2.0], [0.3, 0.2, -0.1, 0.9], [1.0, 0.2, 0.1]),
    "very_far": ([0.5, -60.0, 0.3], Q0, [0.0, 1.0, 0.0]),
    "grazing": ([0.0, -10.0, 0.0], [0.0, 0.0, 0.7, 0.71], [1.0, 0.02, 0.0]),
    "eclipse": ([0.0, -12.0, 0.0], Q0, [0.0, 0.0, 0.0]),
    "behind": ([0.0, 10.0, 0.0], Q0, [0.3, 1.0, 0.5]),
}


def _plain_zbuffer(sx, sy, q, ok, faces, shape, dtype):
    """Every pixel of each face's bounding box tested; the kernels' expressions, in order."""
    H, W = shape
    qbuf, fbuf = np.full(shape, -np.inf, dtype), np.full(shape, -1, np.int32)
    for f in np.flatnonzero(ok):
        (x0, x1, x2), (y0, y1, y2) = sx[faces[f]], sy[faces[f]]
        ymin, ymax = max(0, int(np.ceil(min(y0, y1, y2)))), min(H - 1, int(np.floor(max(y0, y1, y2))))
        xmin, xmax = max(0, int(np.ceil(min(x0, x1, x2)))), min(W - 1, int(np.floor(max(x0, x1, x2))))
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if ymin > ymax or xmin > xmax or abs(area) < 1e-12:
            continue
        inv = 1.0 / area
        py, px = np.mgrid[ymin:ymax + 1, xmin:xmax + 1].astype(float)
        w0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) * inv
        w1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) * inv
        w2 = 1.0 - w0 - w1
        qq = w0 * q[faces[f, 0]] + w1 * q[faces[f, 1]] + w2 * q[faces[f, 2]]
        win = qbuf[ymin:ymax + 1, xmin:xmax + 1]
        new = (w0 >= 0) & (w1 >= 0) & (w2 >= 0) & (qq > win)
        win[new] = qq[new]
        fbuf[ymin:ymax + 1, xmin:xmax + 1][new] = f
    return qbuf, fbuf


class PlainBackend:
    """The raster back end's G-buffer the plain way (no state kept between frames)."""

    def __init__(self, fast):
        self.fast = fast  # the RasterBackend under test: same target, rig, lighting

    def prepare(self, sun_T):
        b = self.fast
        b.prepare(sun_T)  # light axes and shadow-map parameters (the map itself is redrawn below)
        rad, tpm = b._s_par[0], b._s_par[1]
        p = b.target.vertices @ b.L_T.T
        sx, sy = (p[:, 0] + rad) * tpm - 0.5, (p[:, 1] + rad) * tpm - 0.5
        n = b.lighting.shadow_map
        self.smap, _ = _plain_zbuffer(sx, sy, p[:, 2], b._all, b.target.faces, (n, n), np.float32)

    def view(self, R_camT, t_cam):
        b, rig = self.fast, self.fast.rig
        p = b.target.vertices @ R_camT.T + t_cam
        z = p[:, 2]
        zs = np.where(z > 0.05, z, 1.0)
        sx, sy = rig.fx * p[:, 0] / zs + rig.cx, rig.fy * p[:, 1] / zs + rig.cy
        ok = (z > 0.05)[b.target.faces].all(axis=1)
        qbuf, fbuf = _plain_zbuffer(sx, sy, 1.0 / zs, ok, b.target.faces, (rig.height, rig.width), np.float64)
        with np.errstate(divide="ignore"):
            depth = np.where(fbuf >= 0, 1.0 / qbuf, np.inf)
        return depth, fbuf, self._lit(depth, fbuf, R_camT, t_cam)

    def _lit(self, depth, fbuf, R_camT, t_cam):
        b, rig = self.fast, self.fast.rig
        R, o = R_camT.T, -R_camT.T @ t_cam
        rows, cols = np.nonzero(fbuf >= 0)
        z = depth[rows, cols]
        xc, yc = (cols - rig.cx) * z / rig.fx, (rows - rig.cy) * z / rig.fy
        p = [R[i, 0] * xc + R[i, 1] * yc + R[i, 2] * z + o[i] for i in range(3)]
        L, (rad, tpm, bias) = b.L_T, b._s_par
        sa = (L[0, 0] * p[0] + L[0, 1] * p[1] + L[0, 2] * p[2] + rad) * tpm - 0.5
        sb = (L[1, 0] * p[0] + L[1, 1] * p[1] + L[1, 2] * p[2] + rad) * tpm - 0.5
        hs = L[2, 0] * p[0] + L[2, 1] * p[1] + L[2, 2] * p[2]
        ja, jb, n = np.floor(sa).astype(int), np.floor(sb).astype(int), self.smap.shape[0]
        acc = np.zeros(z.shape)
        for di in range(2):
            for dj in range(2):
                acc += 0.25 * (hs + bias >= self.smap[np.clip(jb + di, 0, n - 1), np.clip(ja + dj, 0, n - 1)])
        lit = np.zeros(depth.shape, np.float32)
        lit[rows, cols] = acc
        return lit


def _pairs(renderer, order):
    return {name: renderer.render(*(np.array(v, float) for v in POSES[name]), frame=i)
            for i, name in enumerate(order)}


@pytest.fixture(scope="module")
def plain_frames():
    """The pose set through the plain G-buffer, at 320 x 240 with a 256-texel shadow map (test time)."""
    r = Renderer(rig=StereoRig(width=320, height=240), lighting=Lighting(shadow_map=256))
    r.backend = PlainBackend(r.backend)
    return _pairs(r, list(POSES))


def _assert_same(frames, ref):
    for name, f in frames.items():
        g = ref[name]
        assert f.mask.any() == g.mask.any(), name
        for a, b, what in ((f.left, g.left, "left"), (f.right, g.right, "right"), (f.depth, g.depth, "depth")):
            assert np.array_equal(a, b), f"{name} {what}: {np.count_nonzero(a != b)} pixels differ"


def test_images_equal_the_plain_zbuffer(plain_frames):
    r = Renderer(rig=StereoRig(width=320, height=240), lighting=Lighting(shadow_map=256))
    _assert_same(_pairs(r, list(POSES)), plain_frames)
    # the pose set lights and hides the target: some images show it, some don't, some have shadows
    assert plain_frames["lit_near"].mask.mean() > 0.3 and not plain_frames["behind"].mask.any()


def test_images_independent_of_history_and_threads(plain_frames):
    """Frames in another order (a near frame's area cleared for a far one) and on one thread."""
    r = Renderer(rig=StereoRig(width=320, height=240), lighting=Lighting(shadow_map=256))
    order = ["lit_near", "very_far", "backlit_near", "behind", "offcentre", "lit_far", "grazing", "eclipse",
             "backlit_far"]
    frames = {name: r.render(*(np.array(v, float) for v in POSES[name]), frame=list(POSES).index(name))
              for name in order}
    _assert_same(frames, plain_frames)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        _assert_same(_pairs(r, list(POSES)), plain_frames)
    finally:
        numba.set_num_threads(threads)


def test_full_size_frames_equal_the_plain_zbuffer():
    """The default 640 x 480 rig and 1024-texel shadow map, lit and backlit, near and far."""
    names = ["lit_far", "backlit_near", "offcentre"]
    fast = Renderer()
    plain = Renderer(target=fast.target)
    plain.backend = PlainBackend(plain.backend)
    _assert_same(_pairs(fast, names), _pairs(plain, names))
