"""What every report uses: result columns, summary files, block parameters, the figure backend.

The bottom of :mod:`rpo.systems.reports`: it imports no other report module.
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np

from rpo.systems.outputs import write_atomic


def vector(samples: np.ndarray, name: str, n: int = 3) -> np.ndarray:
    """Columns ``name[1..n]`` of a result as an ``(N, n)`` array.

    Parameters
    ----------
    samples : structured ndarray
        Recorded results, one field per ``component.variable``.
    name : str
        ``component.variable`` without the index, e.g. ``"dynamics.r_CT_C"``.
    n : int
        Number of elements.
    """
    return np.column_stack([samples[f"{name}[{i}]"] for i in range(1, n + 1)])


def reliable_count(samples: np.ndarray) -> int:
    """Images the estimator classified reliable.

    ``meas_reliable`` holds the class of the last processed image: read it
    where ``images_processed`` grows, and at t0 for the picture of the
    initialisation.

    Parameters
    ----------
    samples : structured ndarray
        Recorded results with ``estimator.images_processed`` and
        ``estimator.meas_reliable``.
    """
    n = samples["estimator.images_processed"]
    new = np.flatnonzero(np.diff(n) > 0) + 1
    first = int(n[0] > 0 and samples["estimator.meas_reliable"][0] > 0.5)
    return int(np.sum(samples["estimator.meas_reliable"][new] > 0.5)) + first


def error_rows(what: str, unit: str, x: np.ndarray, judged: str) -> dict:
    """Median, 95th percentile and maximum of an estimation error, as summary rows.

    Parameters
    ----------
    what : str
        ``"position"`` or ``"attitude"``: the keys are ``est_<what>_error_<stat>``.
    unit : str
        Unit of ``x`` for the labels (``"m"``, ``"deg"``).
    x : (N,) ndarray
        The judged errors; NaN statistics when there are none.
    judged : str
        What the errors are judged over, in the labels (``"after 20 s"``).

    Returns
    -------
    dict
        Key -> ``(label, value)`` rows for :func:`write_summary`.
    """
    stats = ([float(np.median(x)), float(np.percentile(x, 95)), float(np.max(x))] if x.size
             else [float("nan")] * 3)
    return {f"est_{what}_error_{stat}": (f"{what} error {judged}, {stat} [{unit}]", value)
            for stat, value in zip(("median", "p95", "max"), stats)}


def image_rows(samples: np.ndarray) -> dict:
    """The estimator's image counts (processed, reliable, unreliable), as summary rows.

    Parameters
    ----------
    samples : structured ndarray
        Recorded results with ``estimator.images_processed`` and
        ``estimator.meas_reliable``.

    Returns
    -------
    dict
        Key -> ``(label, value)`` rows for :func:`write_summary`.
    """
    n_img = int(samples["estimator.images_processed"][-1])
    reliable = reliable_count(samples)
    return {"images_processed": ("images processed", n_img),
            "measurements_reliable": ("measurements reliable", reliable),
            "measurements_unreliable": ("measurements unreliable", n_img - reliable)}


def timing_rows(result) -> dict:
    """A run's wall time and real-time factor, as summary rows.

    Parameters
    ----------
    result : RunResult
        The run (``wall_time`` [s], ``real_time_factor``).

    Returns
    -------
    dict
        Key -> ``(label, value)`` rows for :func:`write_summary`.
    """
    return {"wall_time": ("wall time [s]", result.wall_time),
            "real_time_factor": ("real-time factor", result.real_time_factor)}


def block_params(spec, raw: dict) -> dict:
    """Block parameters from FMI start values (vectors re-assembled from ``name[i]``).

    Parameters
    ----------
    spec : BlockSpec
        The block's declaration.
    raw : dict
        A component's parameter values by FMI scalar name.

    Returns
    -------
    dict
        Values by parameter name, for the block's constructor; parameters
        the system does not set are left out (their defaults apply).
    """
    out = {}
    for p in spec.params:
        if p.size == 1 and p.name in raw:
            out[p.name] = raw[p.name]
        elif p.size > 1 and f"{p.name}[1]" in raw:
            vals = list(np.atleast_1d(p.default_value()))
            for k in range(p.size):
                vals[k] = raw.get(f"{p.name}[{k + 1}]", vals[k])
            out[p.name] = vals
    return out


# Every summary key of the shipped reports and its unit ("1": a count or a ratio). Keys are what
# programs read (summary.json "values", rpo.Result.summary, campaign metrics); the labels of
# summary.txt are for people. The campaign report takes a summary metric's unit from here.
SUMMARY_UNITS = {
    "simulated_time": "s",
    "judged_after": "s",  # errors are judged from this time on (the transient before it is left out)
    "position_error_max_abs_T": "m",  # per axis X_T, Y_T, Z_T: true chaser position - guidance reference
    "position_error_rms_T": "m",
    "position_error_norm_max": "m",
    "theta_los_max": "deg",
    "theta_los_max_after": "deg",
    "est_position_error_median": "m",  # |estimated - true r_CT_C|
    "est_position_error_p95": "m",
    "est_position_error_max": "m",
    "est_attitude_error_median": "deg",  # angle between estimated and true q_TC
    "est_attitude_error_p95": "deg",
    "est_attitude_error_max": "deg",
    "images_processed": "1",
    "measurements_reliable": "1",
    "measurements_unreliable": "1",
    "prior_attitude_error": "deg",  # issue 11's envelope (rpo.systems.reports.envelope.ENVELOPE)
    "prior_position_error": "m",
    "sun_boresight_angle": "deg",
    "initial_range": "m",
    "tumble_rate": "deg/s",
    "usable_images": "1",
    "first_usable_time": "s",
    "converged": "1",
    "convergence_time": "s",
    "false_reliable": "1",
    "attitude_error_final": "deg",
    "position_error_final": "m",
    "estimator_time_per_image": "s",
    "tracking_error_max_abs_T": "m",  # truth loop: true chaser position - guidance reference, per axis
    "tracking_error_rms_T": "m",
    "tracking_error_norm_max": "m",
    "delta_v": "m/s",  # thruster delta-v, accumulated over the run
    "r_TC_H_start": "m",
    "r_TC_H_end": "m",
    "drift": "m",
    "wall_time": "s",
    "real_time_factor": "1",
    "cpu_time_per_fmu": "s",
}

#: Summary keys that describe a run's conditions, not its outcome (issue 11's envelope: the
#: campaign report plots success and error against them, rpo.systems.campaign.envelope).
CONDITION_KEYS = ("prior_attitude_error", "prior_position_error", "sun_boresight_angle", "initial_range",
                  "tumble_rate")


def write_summary(out_dir: Path, title: str, rows: dict) -> dict:
    """``summary.txt`` (aligned, for people) and ``summary.json`` (for programs) in ``out_dir``.

    ``summary.json`` is ``{"title", "values", "units", "labels"}``, each a
    map by snake_case key: ``values["position_error_norm_max"]`` is a number
    (or a list, or a map), ``units[...]`` its unit, ``labels[...]`` the line
    of ``summary.txt``.

    Parameters
    ----------
    out_dir : Path
        Created if missing.
    title : str
        First line of ``summary.txt``.
    rows : dict
        Key -> ``(label, value)``, the key one of :data:`SUMMARY_UNITS`;
        floats print with 4 significant digits in the text, in full in the
        JSON. A row keyed by its label alone (``"drift [m]": 0.1``, the old
        form) gets a key made from the label and the unit in its brackets.

    Returns
    -------
    dict
        What ``summary.json`` holds.

    Raises
    ------
    KeyError
        A ``(label, value)`` row whose key has no unit in :data:`SUMMARY_UNITS`.
    """
    values, units, labels = {}, {}, {}
    for key, row in rows.items():
        if isinstance(row, tuple) and len(row) == 2 and isinstance(row[0], str):
            if key not in SUMMARY_UNITS:
                raise KeyError(f"summary key {key!r} has no unit in SUMMARY_UNITS")
            (labels[key], values[key]), units[key] = row, SUMMARY_UNITS[key]
        else:
            new = label_key(key)
            values[new], labels[new] = row, key
            found = re.search(r"\[([^\]]+)\]\s*$", key)
            units[new] = found[1] if found else "1"
    out_dir.mkdir(parents=True, exist_ok=True)
    width = max(len(v) for v in labels.values())
    lines = [title, "=" * len(title)] + [f"{labels[k]:<{width}}  {_fmt(v)}" for k, v in values.items()]
    data = {"title": title, "values": values, "units": units, "labels": labels}
    # atomic: a reader (a campaign collecting summaries) sees the old file or the whole new one
    write_atomic(out_dir / "summary.txt", "\n".join(lines) + "\n")
    write_atomic(out_dir / "summary.json", json.dumps(data, indent=2, default=float) + "\n")
    print("\n".join(lines))
    return data


def label_key(label: str) -> str:
    """A snake_case key from a display label: ``"drift |r| [m]"`` -> ``"drift_r"``."""
    text = re.sub(r"\[[^\]]*\]\s*$", "", label).strip().lower()
    return re.sub(r"[^0-9a-z]+", "_", text).strip("_")


def save_figure(fig, path: Path, **savefig_kw) -> None:
    """Save a matplotlib figure as a fresh file, atomically (never through a link at ``path``).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : Path
        The image file; its suffix names the format (``.png``).
    **savefig_kw
        Passed to ``Figure.savefig`` (``dpi``).
    """
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        # tight_layout() placed the axes and left a placeholder engine, for which savefig would
        # run one more draw (a layout pass that moves nothing): ~0.1 s a figure, the same pixels
        fig.set_layout_engine(None)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", **savefig_kw)
    write_atomic(path, buffer.getvalue())


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def figure():
    """``matplotlib.pyplot`` on the file-only Agg backend (no display needed).

    Imported on first use: a run without a report never loads matplotlib.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
