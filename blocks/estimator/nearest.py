"""Nearest model point of each measured point: the pairing of ICP (Fig. 6, box 3) and its scores.

pykdtree where it is installed, scipy's ``cKDTree`` otherwise. Both are exact
nearest-neighbour searches that add the squared coordinate differences in the
same order, so they give the same indices and the same distances, bit for bit
(``tests/blocks/estimator/test_nearest.py``; ties between two model points at
exactly the same distance aside). pykdtree builds the tree of a 1000-point
front surface in ~0.04 ms against ~0.2 ms and answers a query of ~1700
points in ~0.4-0.6 ms against ~1.1 ms on this 2-core machine (issue 13,
``docs/performance.md``). ICP queries ~10 times an image, the acquisition
thousands of times.
"""

from __future__ import annotations

import numpy as np

try:  # an optional speed-up: the estimator's results do not depend on it
    from pykdtree.kdtree import KDTree as _PyKDTree
except ImportError:  # pragma: no cover - exercised by forcing BACKEND in the tests
    _PyKDTree = None
from scipy.spatial import cKDTree

__all__ = ["BACKEND", "NearestPoints"]

#: "pykdtree" when it is installed, else "scipy"; a test sets it to compare the two.
BACKEND = "pykdtree" if _PyKDTree is not None else "scipy"


class NearestPoints:
    """The model points, ready for nearest-point queries.

    Parameters
    ----------
    points : (m, 3) ndarray
        Model points [m] (any frame; the queries are in the same one).
    """

    def __init__(self, points: np.ndarray) -> None:
        self.points = np.ascontiguousarray(points, dtype=np.float64)
        self.backend = BACKEND
        self._tree = _PyKDTree(self.points) if self.backend == "pykdtree" else cKDTree(self.points)

    def query(self, x: np.ndarray, upper: float = np.inf, workers: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Distance to and index of the nearest model point of each row of ``x``.

        Parameters
        ----------
        x : (n, 3) ndarray
            Query points [m].
        upper : float
            Distance bound [m]: a point with no model point within it gets
            distance ``inf`` and index ``m`` (``len(points)``), as in scipy.
        workers : int
            Threads of scipy's query (pykdtree uses its own OpenMP threads).

        Returns
        -------
        d : (n,) float64 ndarray
        idx : (n,) intp ndarray
        """
        x = np.ascontiguousarray(x, dtype=np.float64)
        if self.backend == "pykdtree":
            if len(x) == 0:  # pykdtree refuses an empty query
                return np.zeros(0), np.zeros(0, dtype=np.intp)
            d, idx = self._tree.query(x, distance_upper_bound=None if np.isinf(upper) else upper)
            return d, idx.astype(np.intp)
        return self._tree.query(x, distance_upper_bound=upper, workers=workers)
