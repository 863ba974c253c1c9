"""Surface kinds of the target's faces: the ids a :class:`TargetModel` carries.

The ids name what a face is made of, after the paper's §2.1 list of MLI kinds:
second-surface aluminised Kapton (gold), solar cells, beta cloth (white,
matte) and matte structure. They are geometry, not optics: the renderer's
reflectance table (``TABLE`` in ``renderer/materials.py``) has one row per id,
in this order.
"""

from __future__ import annotations

MLI_GOLD = 0
SOLAR_CELL = 1
WHITE_MATTE = 2
MATTE_GREY = 3

#: Name of each id, indexed by id.
NAMES = ("mli_gold", "solar_cell", "white_matte", "matte_grey")
