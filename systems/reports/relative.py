"""The chaser's true position in {T}, as the closed-loop reports read it."""

from __future__ import annotations

import numpy as np

from rpo.blocks.frames import dcm
from rpo.systems.reports.common import vector

SETTLE_S = 60.0  # the paper's transient of the closed loop; the error bounds apply after it


def chaser_in_T(samples: np.ndarray, prefix: str = "dynamics") -> np.ndarray:
    """True chaser position relative to the target in {T}: r_TC_T = -D_TC r_CT_C.

    Parameters
    ----------
    samples : structured ndarray
        Recorded results with ``<prefix>.r_CT_C[1..3]`` and ``<prefix>.q_TC[1..4]``.
    prefix : str
        The component holding the pose.

    Returns
    -------
    (N, 3) ndarray
        Chaser position in {T} [m].
    """
    r_CT_C = vector(samples, f"{prefix}.r_CT_C")
    q_TC = vector(samples, f"{prefix}.q_TC", 4)
    return np.array([-dcm(q) @ r for q, r in zip(q_TC, r_CT_C)])
