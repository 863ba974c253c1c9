"""Vision estimator: stereo, front-surface model, ICP (and the EKF and block).

The vision pieces (Terui §2.3-2.5) are plain functions and frozen dataclasses:

* :func:`stereo.stereo_points` - area-based stereo (SAD, eqs. 1-3) -> points in {C};
* :class:`front_surface.FrontSurfaceModel` - visible model points at a pose;
* :func:`icp.icp` - registration of the points onto the model (Fig. 6, Horn);
* :func:`registration.register` - front surface + ICP, the front surface refreshed once.

The EKF and the estimator block live in their own modules (``ekf``, ``block``)
and are imported from there, not here, to keep this import light.
"""

from rpo.blocks.estimator.front_surface import FrontSurface, FrontSurfaceModel, front_surface
from rpo.blocks.estimator.icp import IcpConfig, IcpResult, icp
from rpo.blocks.estimator.registration import register
from rpo.blocks.estimator.stereo import StereoConfig, StereoResult, stereo_points

__all__ = [
    "FrontSurface", "FrontSurfaceModel", "front_surface",
    "IcpConfig", "IcpResult", "icp", "register",
    "StereoConfig", "StereoResult", "stereo_points",
]
