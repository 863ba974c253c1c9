"""Metrics of one run (summary values, reductions of result columns) and criteria."""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from rpo.systems.campaign.spec import Criterion, Metric

__all__ = ["reduce", "evaluate", "judge", "recorded_columns"]


def reduce(time: np.ndarray, values: np.ndarray, how: str, after: float | None = None) -> float:
    """Reduce a recorded signal to one number.

    Parameters
    ----------
    time : (N,) ndarray
        Sample times [s].
    values : (N,) or (N, n) ndarray
        The column; a vector is reduced over its Euclidean norm per sample.
    how : {"final", "max_abs", "rms", "mean", "min", "max"}
        The reduction.
    after : float, optional
        Only samples with ``time >= after`` [s].

    Returns
    -------
    float
        NaN when no sample is left (``after`` beyond the run).
    """
    v = np.asarray(values, dtype=float)
    if v.ndim == 2:
        v = np.linalg.norm(v, axis=1)
    if after is not None:
        v = v[np.asarray(time) >= after - 1e-9]  # sample times are t0 + n*h0: allow round-off
    if v.size == 0:
        return math.nan
    if how == "final":
        return float(v[-1])
    if how == "max_abs":
        return float(np.max(np.abs(v)))
    if how == "rms":
        return float(np.sqrt(np.mean(v * v)))
    if how == "mean":
        return float(np.mean(v))
    if how == "min":
        return float(np.min(v))
    if how == "max":
        return float(np.max(v))
    raise ValueError(f"unknown reduction {how!r}")


def evaluate(metrics: Sequence[Metric], column, time: np.ndarray, summary: Mapping[str, Any]) -> dict[str, float]:
    """Every metric of a finished run.

    Parameters
    ----------
    metrics : sequence of Metric
        From the campaign file.
    column : callable
        ``column(name)`` gives a recorded column, ``(N,)`` or ``(N, n)``
        (:meth:`rpo.Result.column`).
    time : (N,) ndarray
        Sample times [s].
    summary : mapping
        The scenario report's summary.

    Returns
    -------
    dict
        Metric name -> float (NaN where the summary has no such number).
    """
    out = {}
    for m in metrics:
        if m.summary is not None:
            value = summary.get(m.summary)
            if m.item is not None:  # a list entry such as "median / p95 / max": one element of it
                value = value[m.item] if isinstance(value, (list, tuple)) and m.item < len(value) else None
            out[m.name] = float(value) if isinstance(value, (int, float)) else math.nan
        else:
            out[m.name] = reduce(time, column(m.column), m.reduce, m.after)
    return out


def judge(values: Mapping[str, float], criteria: Sequence[Criterion]) -> tuple[dict[str, bool], str]:
    """Each criterion's verdict, and the first violation as one line ("" when all hold)."""
    verdicts, first = {}, ""
    for c in criteria:
        v = values.get(c.metric, math.nan)
        ok = math.isfinite(v) and (c.min is None or v >= c.min) and (c.max is None or v <= c.max)
        verdicts[c.metric] = ok
        if not ok and not first:
            first = f"{c.metric} = {v:.6g} outside [{_bound(c.min, '-inf')}, {_bound(c.max, 'inf')}]"
    return verdicts, first


def _bound(b: float | None, unbounded: str) -> str:
    return unbounded if b is None else f"{b:g}"


def recorded_columns(metrics: Sequence[Metric]) -> list[str] | None:
    """What a run must record for its metrics (None: nothing to reduce, record the default)."""
    names = list(dict.fromkeys(m.column for m in metrics if m.column is not None))
    # a vector base name records its elements: an element named as well would be recorded twice
    names = [n for n in names if not (n.endswith("]") and n.rsplit("[", 1)[0] in names)]
    return names or None
