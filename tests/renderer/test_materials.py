"""The reflectance table has one row per surface id of the scene."""

import numpy as np

from rpo.blocks.scene import surfaces
from rpo.renderer.materials import FIELDS, TABLE


def test_one_row_per_surface_id():
    assert TABLE.shape == (len(surfaces.NAMES), len(FIELDS))
    ids = [getattr(surfaces, name.upper()) for name in surfaces.NAMES]
    assert ids == list(range(len(surfaces.NAMES)))


def test_rows_in_id_order():
    # the white beta cloth is the brightest diffuse surface, the solar cells the glossiest
    assert np.argmax(TABLE[:, FIELDS.index("albedo")]) == surfaces.WHITE_MATTE
    assert np.argmax(TABLE[:, FIELDS.index("shininess")]) == surfaces.SOLAR_CELL
