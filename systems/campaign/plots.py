"""The campaign report's figures: metric histograms and metric-vs-input scatter plots.

Each function takes a :class:`~rpo.systems.campaign.report.CampaignTable`-like
record (``columns``, ``dispersed``, ``metrics``, ``criteria``, ``units``) and
writes one PNG. Runs are drawn in three classes, the same colour everywhere:
passed, finished but outside a criterion, and failed (FMU error, NaN, timeout;
no metric value, so marked in a strip along the bottom of each panel, inside it).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

__all__ = ["histograms", "histogram_figure", "scatter", "scatter_figure", "success_rate", "label", "rate_bins"]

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


def _integer_valued(v: np.ndarray) -> bool:
    """All finite values are whole numbers (counts, 0/1 flags): bins and ticks on integers."""
    f = v[np.isfinite(v)]
    return f.size > 0 and bool(np.all(f == np.round(f)))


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
    fig = histogram_figure(t)
    if fig is None:
        return None
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def histogram_figure(t):
    """The figure of :func:`histograms` (None without a finite metric value)."""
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
        if _integer_valued(v):  # one bar per whole number, centred on it: no bar straddles 0.5
            edges = np.arange(np.min(v[finite]) - 0.5, np.max(v[finite]) + 1.0)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        else:
            edges = np.histogram_bin_edges(v[finite], bins=min(30, max(5, int(np.sqrt(finite.sum())) + 1)))
        ax.hist([v[passed & finite], v[outside & finite]], bins=edges, stacked=True,
                color=[PASSED, OUTSIDE], label=["passed", "outside a criterion"], edgecolor="white", linewidth=0.5)
        _bounds(ax, t.criteria.get(name), horizontal=False)
        ax.set_xlabel(label(name, t.units), fontsize=9)
        ax.set_ylabel("runs", fontsize=9)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # run counts: no 0.5 runs on the axis
        ax.tick_params(labelsize=8)
        ax.xaxis.get_major_formatter().set_useOffset(False)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    n_failed = int((t.columns["status"] != "ok").sum())
    fig.suptitle(f"{t.name}: metric distributions over {len(t)} runs (dashed: criteria; "
                 f"{n_failed} failed run(s) have no value)", fontsize=10)
    fig.tight_layout()
    return fig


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
    fig = scatter_figure(t, metric, inputs)
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def scatter_figure(t, metric: str, inputs: list[str]):
    """The figure of :func:`scatter` (``inputs`` not empty)."""
    plt = _plt()
    ncols = min(_NCOLS, len(inputs))
    nrows = math.ceil(len(inputs) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 2.9 * nrows), squeeze=False, sharey=True)
    passed, outside, failed = _classes(t)
    y = t.columns[metric].astype(float)
    y_fail, ylim, log = _failed_strip(y, t.criteria.get(metric), failed.any())
    for ax, name in zip(axes.flat, inputs):
        x = t.columns[name].astype(float)
        ax.scatter(x[passed], y[passed], s=9, color=PASSED, label="passed")
        ax.scatter(x[outside], y[outside], s=16, color=OUTSIDE, marker="D", label="outside a criterion")
        if failed.any():  # no metric: a cross in a strip below the data, inside the panel
            ax.axhspan(ylim[0], _strip_top(ylim, y_fail, log), color="0.93", zorder=0, lw=0)
            ax.scatter(x[failed], np.full(failed.sum(), y_fail), s=30, color=FAILED, marker="x",
                       label="failed / timeout (no metric)")
            unplaced = int((failed & ~np.isfinite(x)).sum())  # an input the run never reported (a condition)
            if unplaced:
                ax.text(0.98, 0.02, f"{unplaced} failed: no value", transform=ax.transAxes, ha="right",
                        va="bottom", fontsize=6, color=FAILED)
        _bounds(ax, t.criteria.get(metric), horizontal=True)
        ax.set_yscale("log" if log else "linear")
        ax.set_ylim(*ylim)
        if _integer_valued(y) and not log:  # counts and 0/1 flags: no 0.5 on the axis
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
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
    # the legend below the panels: above them it runs into the title on a narrow figure
    fig.legend(handles, names, loc="lower center", fontsize=8, ncols=3, frameon=False)
    fig.suptitle(f"{t.name}: {metric} against each dispersed input", fontsize=10, x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0.07 / nrows, 1, 0.96))
    return fig


def _failed_strip(y: np.ndarray, criterion: dict | None, with_failed: bool) -> tuple[float, tuple, bool]:
    """Where failed runs go (a y below the data), the y limits, and whether to use a log axis.

    Errors spanning more than two decades (0.3 deg to 180 deg) get a log axis,
    so the converged runs are not a flat line at zero.
    """
    f = y[np.isfinite(y)]
    marks = [b for b in (criterion or {}).values() if b is not None]
    values = np.concatenate([f, marks]) if f.size or marks else np.array([0.0, 1.0])
    log = bool(np.all(values > 0) and values.max() / values.min() > 100.0)
    lo, hi = (np.log10(values.min()), np.log10(values.max())) if log else (values.min(), values.max())
    span = (hi - lo) or max(abs(hi), 1.0)
    # a fifth of the data's span below it for the strip (when there are failed runs), 5 % above
    bottom = lo - (0.2 if with_failed else 0.05) * span
    fail = lo - 0.12 * span
    top = hi + 0.05 * span
    if log:
        return 10.0 ** fail, (10.0 ** bottom, 10.0 ** top), True
    return fail, (bottom, top), False


def _strip_top(ylim: tuple, y_fail: float, log: bool) -> float:
    """Upper edge of the failed-run strip: as far above its marks as the panel's bottom is below."""
    if log:
        return y_fail * (y_fail / ylim[0])
    return y_fail + (y_fail - ylim[0])


def rate_bins(x: np.ndarray, ok: np.ndarray, n_bins: int = 6) -> list[tuple[float, float, int, int]]:
    """Success counts of runs binned by one input.

    Parameters
    ----------
    x : (N,) ndarray
        The input per run (NaN: left out).
    ok : (N,) bool ndarray
        Whether each run passed.
    n_bins : int
        Equal-width bins over the finite range of ``x``.

    Returns
    -------
    list of (low, high, passed, runs)
        One entry per bin, low to high; the last bin includes its upper edge.
    """
    finite = np.isfinite(x)
    if not finite.any():
        return []
    lo, hi = float(np.min(x[finite])), float(np.max(x[finite]))
    edges = np.linspace(lo, hi if hi > lo else lo + 1.0, n_bins + 1)
    which = np.clip(np.searchsorted(edges, x[finite], side="right") - 1, 0, n_bins - 1)
    passed = ok[finite]
    return [(float(edges[b]), float(edges[b + 1]), int(passed[which == b].sum()), int((which == b).sum()))
            for b in range(n_bins)]


def success_rate(t, inputs: list[str], path: Path, interval, n_bins: int = 6) -> Path | None:
    """Success rate against each input: binned bars with run counts and 95 % intervals.

    Parameters
    ----------
    t : CampaignTable
        The campaign's table.
    inputs : list of str
        Columns to bin by, one panel each.
    path : Path
        The PNG to write.
    interval : callable
        ``interval(k, n) -> (low, high)``, the 95 % interval of ``k / n``
        (the report's Wilson interval).
    n_bins : int
        Equal-width bins per input.

    Returns
    -------
    Path or None
        ``path``, or None when there is no input to plot.
    """
    if not inputs:
        return None
    plt = _plt()
    ncols = min(3, len(inputs))
    nrows = math.ceil(len(inputs) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.4 * ncols, 3.1 * nrows), squeeze=False, sharey=True)
    ok = t.columns["passed"].astype(bool)
    for ax, name in zip(axes.flat, inputs):
        bins = [b for b in rate_bins(t.columns[name].astype(float), ok, n_bins) if b[3]]
        centre = np.array([(b[0] + b[1]) / 2 for b in bins])
        width = np.array([b[1] - b[0] for b in bins])
        rate = np.array([b[2] / b[3] for b in bins])
        lo_hi = np.array([interval(b[2], b[3]) for b in bins]).reshape(-1, 2)
        ax.bar(centre, rate, width=0.9 * width, color=PASSED, alpha=0.8)
        # clipped at 0: at k = n the upper bound is 1.0 and rate - 1.0 may round to -1e-16
        yerr = np.maximum(0.0, [rate - lo_hi[:, 0], lo_hi[:, 1] - rate])
        ax.errorbar(centre, rate, yerr=yerr, fmt="none", ecolor="0.2",
                    capsize=3, lw=0.9)
        for c, b in zip(centre, bins):  # the counts behind each bar: 1/2 and 50/100 are not the same evidence
            ax.text(c, 1.03, f"{b[2]}/{b[3]}", ha="center", va="bottom", fontsize=7)
        ax.set_ylim(0, 1.15)
        ax.set_yticks([0, 0.25, 0.5, 0.75, 1.0])
        ax.set_xlabel(label(name, t.units), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, axis="y", lw=0.4)
    for row in axes:
        row[0].set_ylabel("success rate (passed / runs)", fontsize=8)
    for ax in list(axes.flat)[len(inputs):]:
        ax.set_visible(False)
    n, k = len(t), int(ok.sum())
    fig.suptitle(f"{t.name}: success rate against each dispersed dimension ({k}/{n} passed overall; "
                 f"bars: 95 % Wilson intervals; labels: passed/runs per bin)", fontsize=9, x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
