"""What every report uses: result columns, summary files, the figure backend.

The bottom of :mod:`rpo.systems.reports`: it imports no other report module.
"""

from __future__ import annotations

import io
import json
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


def write_summary(out_dir: Path, title: str, rows: dict) -> None:
    """``summary.txt`` (aligned, human) and ``summary.json`` (machine) in ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        Created if missing.
    title : str
        First line of ``summary.txt``.
    rows : dict
        Label (with its unit) -> number, list or dict; floats print with 4
        significant digits in the text, in full in the JSON.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    width = max(len(k) for k in rows)
    lines = [title, "=" * len(title)] + [f"{k:<{width}}  {_fmt(v)}" for k, v in rows.items()]
    # atomic: a reader (a campaign collecting summaries) sees the old file or the whole new one
    write_atomic(out_dir / "summary.txt", "\n".join(lines) + "\n")
    write_atomic(out_dir / "summary.json", json.dumps(rows, indent=2, default=float) + "\n")
    print("\n".join(lines))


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
