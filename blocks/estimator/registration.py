"""Model matching in one call: front-surface model + ICP, refreshed once.

The front surface is computed at the predicted pose, which is wrong by up to
the prediction error; near a visibility change (an edge of the bus, the
paddle coming into view) the wrong set of model points can hold ICP in a
local minimum. Recomputing the front surface at the first ICP pose and
running ICP again from there (``passes=2``) removes most of those cases at
the cost of a second, short ICP (2-4 iterations). Measured on the default
target from 10 deg / 0.5 m (``bench/bench_icp.py``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from rpo.blocks.estimator.front_surface import FrontSurface, FrontSurfaceModel
from rpo.blocks.estimator.icp import IcpConfig, IcpResult, icp

__all__ = ["register"]


def register(points_C: np.ndarray, surface: FrontSurfaceModel, rig: Any, q_TC0: np.ndarray, r_CT_C0: np.ndarray,
             config: IcpConfig = IcpConfig(), n_model_points: int = 1000, passes: int = 2,
             first_front: FrontSurface | None = None) -> tuple[IcpResult, FrontSurface]:
    """Pose of the target from measured points, front surface refreshed.

    Parameters
    ----------
    points_C : (n, 3) ndarray
        Measured stereo points in {C} [m].
    surface : FrontSurfaceModel
        The prepared target model.
    rig : StereoRig
        Camera geometry.
    q_TC0 : (4,) ndarray
        Predicted quaternion {C} -> {T}, scalar-last.
    r_CT_C0 : (3,) ndarray
        Predicted chaser -> target position in {C} [m].
    config : IcpConfig
        ICP parameters (each pass).
    n_model_points : int
        Front-surface points per pass.
    passes : int
        1 = the paper's single ICP; 2 = refresh the front surface once.
    first_front : FrontSurface, optional
        The front surface at the predicted pose, when the caller already has it.

    Returns
    -------
    result : IcpResult
        The last successful pass (iterations summed over the passes); the
        first pass's failure if it failed.
    front : FrontSurface
        The model points of that pass (to draw, as in the paper's Fig. 14).
    """
    q, r = np.asarray(q_TC0, float), np.asarray(r_CT_C0, float)
    front = first_front if first_front is not None else surface.visible(q, r, rig, n_model_points)
    result = icp(points_C, front.points_T, front.normals_T, q, r, config)
    for _ in range(passes - 1):
        if not result.ok:
            break
        front2 = surface.visible(result.q_TC, result.r_CT_C, rig, n_model_points)
        again = icp(points_C, front2.points_T, front2.normals_T, result.q_TC, result.r_CT_C, config)
        if not again.ok:
            break
        result = replace(again, iterations=result.iterations + again.iterations)
        front = front2
    return result, front
