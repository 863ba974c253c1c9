"""Shared renderer fixtures: one renderer per process (numba kernels load once)."""

import numpy as np
import pytest

from rpo.blocks.frames import IDENTITY_Q
from rpo.renderer.render import Renderer

#: The paper's station-keeping view: chaser at [0, 18, 0] in {T}, {C} aligned with {T}.
R_CT_C_18 = np.array([0.0, -18.0, 0.0])
SUN_C = np.array([0.3, 1.0, 0.5])


@pytest.fixture(scope="session")
def renderer():
    return Renderer()


@pytest.fixture(scope="session")
def frame18(renderer):
    return renderer.render(R_CT_C_18, IDENTITY_Q, SUN_C, frame=0)
