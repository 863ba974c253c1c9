"""Surface materials of the target: the reflectance of each surface id.

Materials follow the paper's §2.1 list of MLI kinds: second-surface
aluminised Kapton (gold, specular and wrinkled), beta cloth (white, matte),
plus solar cells and matte structure. Radiance is relative: a white
Lambertian face lit head-on by the sun has radiance 1 (see
:mod:`rpo.renderer.lighting`).

The wrinkles and the albedo mottling are procedural functions of the surface
point in {T} (:mod:`rpo.renderer.shading`), so the texture is fixed to the target,
moves with it, and is the same seen from both cameras: that is what lets SAD
stereo match it: without wrinkles and mottling the default stereo matches
40 % of the target's pixels instead of 91 % (measured in docs/blocks/vision.md,
with bench/bench_stereo_texture.py).
"""

from __future__ import annotations

import numpy as np

#: Columns of :data:`TABLE`.
FIELDS = ("albedo", "specular", "shininess", "wrinkle", "mottle", "scale")

#: One row per surface id of :mod:`rpo.blocks.scene.surfaces`, in id order:
#: albedo (diffuse, grey), specular weight, Phong exponent, wrinkle normal
#: perturbation amplitude [rad-ish], albedo mottling amplitude (relative),
#: texture spatial scale [1/m] (noise frequency).
TABLE = np.array([
    # albedo specular shininess wrinkle mottle scale
    [0.42, 0.55, 40.0, 0.35, 0.45, 6.0],    # MLI gold: specular, crumpled
    [0.10, 0.25, 200.0, 0.02, 0.50, 4.0],   # solar cells: dark, glassy, cell grid
    [0.80, 0.02, 8.0, 0.05, 0.25, 5.0],     # beta cloth: white matte
    [0.30, 0.05, 10.0, 0.02, 0.30, 8.0],    # structure: grey matte
], dtype=np.float64)
