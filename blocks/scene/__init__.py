"""Vision geometry shared by the camera and the estimator, below both.

* :mod:`~rpo.blocks.scene.rig` - the stereo rig: intrinsics, baseline,
  mounting ``D_KC`` and the line of sight ``R_LOS_C``;
* :mod:`~rpo.blocks.scene.target` - the target model in {T} with its part
  and per-face surface ids, built from boxes or loaded from a mesh file;
* :mod:`~rpo.blocks.scene.surfaces` - the surface ids;
* :mod:`~rpo.blocks.scene.sampling` - area-uniform surface points;
* :mod:`~rpo.blocks.scene.mesh`, :mod:`~rpo.blocks.scene.raycast` - the
  triangle mesh and its first-hit ray query, in numpy and embree (trimesh,
  1.4 s to import, only to read a mesh file).

Image formation (lighting, materials' reflectance, rasteriser) is not here:
it is the renderer (``renderer/``), which imports this package, never the reverse.
"""

from __future__ import annotations

import importlib
from typing import Any

# name -> submodule; resolved on first use (PEP 562) so that the controller,
# which needs only R_LOS_C, does not pay for importing trimesh
_WHERE = {
    "D_KC": "rig", "R_LOS_C": "rig", "StereoRig": "rig",
    "sample_surface": "sampling",
    "DEFAULT_PARTS": "target", "MeshFileError": "target", "PartSpec": "target", "TargetModel": "target",
    "build_target": "target", "default_target": "target", "load_target": "target",
    "target_from_spec": "target",
}

__all__ = list(_WHERE)


def __getattr__(name: str) -> Any:
    """Import a public name from its submodule on first access."""
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))
