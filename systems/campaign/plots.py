"""The campaign report's figures: metric histograms and metric-vs-input scatter plots.

Each function takes a :class:`~rpo.systems.campaign.report.CampaignTable`-like
record (``columns``, ``dispersed``, ``metrics``, ``criteria``, ``units``) and
writes one PNG. Runs are drawn in three classes, the same colour everywhere:
passed, finished but outside a criterion, and failed (FMU error, NaN, timeout;
no metric value, so marked on the bottom edge of each panel).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["histograms", "scatter", "label"]

PASSED, OUTSIDE, FAILED = "#1f77b4", "#ff7f0e", "#d62728"
_NCOLS = 4  # panels per row of a scatter figure: 4 stays legible on a laptop screen at 100 %


def label(name: str, units: dict[str, str]) -> str:
    """Axis label ``name [unit]`` (``[1]`` for dimensionless, nothing when unknown).

    Parameters
    ----------
    name : str
        Column or metric name.
    units : dict
        Name -> unit string.
    """
    unit = units.get(name)
    return f"{name} [{unit}]" if unit else name


def _plt():
    import matplotlib

    matplotlib.use("Agg")  # file-only backend: reports are written on headless workers too
    import matplotlib.pyplot as plt

    return plt


def _classes(t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ok = t.columns["status"] == "ok"
    passed = t.columns["passed"].astype(bool)
    return passed, ok & ~passed, ~ok


def _bounds(ax, criterion: dict | None, horizontal: bool) -> None:
    for key in ("min", "max"):
        if criterion and criterion.get(key) is not None:
            line = ax.axhline if horizontal else ax.axvline
            line(criterion[key], color="0.3", linestyle="--", linewidth=0.9)


def histograms(t, path: Path) -> Path | None:
    """One histogram panel per metric, passed and not-passed runs stacked.

    Parameters
    ----------
    t : CampaignTable
        The campaign's table.
    path : Path
        The PNG to write.

    Returns
    -------
    Path or None
        ``path``, or None when the table has no metric with a finite value.
    """
    names = [m for m in t.metrics if np.isfinite(t.columns[m].astype(float)).any()]
    if not names:
        return None
    plt = _plt()
    ncols = min(3, len(names))
    nrows = math.ceil(len(names) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.4 * nrows), squeeze=False)
    passed, outside, _ = _classes(t)
    for ax, name in zip(axes.flat, names):
        v = t.columns[name].astype(float)
        finite = np.isfinite(v)
        edges = np.histogram_bin_edges(v[finite], bins=min(30, max(5, int(np.sqrt(finite.sum())) + 1)))
        ax.hist([v[passed & finite], v[outside & finite]], bins=edges, stacked=True,
                color=[PASSED, OUTSIDE], label=["passed", "outside a criterion"], edgecolor="white", linewidth=0.5)
        _bounds(ax, t.criteria.get(name), horizontal=False)
        ax.set_xlabel(label(name, t.units), fontsize=9)
        ax.set_ylabel("runs", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.xaxis.get_major_formatter().set_useOffset(False)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    n_failed = int((t.columns["status"] != "ok").sum())
    fig.suptitle(f"{t.name}: metric distributions over {len(t)} runs (dashed: criteria; "
                 f"{n_failed} failed run(s) have no value)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def scatter(t, metric: str, inputs: list[str], path: Path) -> Path | None:
    """One panel per dispersed input: ``metric`` against it, failures marked.

    Parameters
    ----------
    t : CampaignTable
        The campaign's table.
    metric : str
        The metric on the y axes.
    inputs : list of str
        Dispersed columns, one panel each.
    path : Path
        The PNG to write.

    Returns
    -------
    Path or None
        ``path``, or None when there is no input to plot.
    """
    if not inputs:
        return None
    plt = _plt()
    ncols = min(_NCOLS, len(inputs))
    nrows = math.ceil(len(inputs) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 2.9 * nrows), squeeze=False, sharey=True)
    passed, outside, failed = _classes(t)
    y = t.columns[metric].astype(float)
    for ax, name in zip(axes.flat, inputs):
        x = t.columns[name].astype(float)
        ax.scatter(x[passed], y[passed], s=9, color=PASSED, label="passed")
        ax.scatter(x[outside], y[outside], s=16, color=OUTSIDE, marker="D", label="outside a criterion")
        # failed runs have no metric: a cross on the panel's bottom edge at their input value
        ax.scatter(x[failed], np.zeros(failed.sum()), s=30, color=FAILED, marker="x", clip_on=False,
                   transform=ax.get_xaxis_transform(), label="failed / timeout")
        _bounds(ax, t.criteria.get(metric), horizontal=True)
        ax.set_xlabel(label(name, t.units), fontsize=8)
        ax.tick_params(labelsize=7)
        # plain numbers: an offset or a "1e-5" multiplier lands under the neighbouring panel
        ax.ticklabel_format(axis="x", style="plain", useOffset=False)
        ax.locator_params(axis="x", nbins=4)
    for row in axes:
        row[0].set_ylabel(label(metric, t.units), fontsize=8)
    for ax in list(axes.flat)[len(inputs):]:
        ax.set_visible(False)
    handles, names = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="upper right", fontsize=8, ncols=3)
    fig.suptitle(f"{t.name}: {metric} against each dispersed input", fontsize=10, x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
