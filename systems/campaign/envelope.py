"""The report's envelope section: outcome per dispersed dimension, false-reliable rate.

A campaign whose metrics include scenario conditions (summary keys of
:data:`rpo.systems.reports.envelope.CONDITIONS`: the prior's errors, the
Sun's angle from the boresight, range, tumble rate) is judged against those
conditions rather than the raw dispersed columns: a quaternion's four
elements say little on their own, the prior's error angle says what the
estimator faced.
"""

from __future__ import annotations

import numpy as np

from rpo.errors import RpoError
from rpo.systems.campaign.plots import rate_bins

__all__ = ["summary_keys", "condition_metrics", "pooled_rate", "bin_label", "envelope_lines"]


def summary_keys(t) -> dict[str, str]:
    """Metric name -> the summary key it reads, for the table's summary metrics.

    Parameters
    ----------
    t : CampaignTable
        The campaign's table (its ``file`` is parsed).
    """
    from rpo.systems.campaign.spec import parse_campaign

    try:
        metrics = parse_campaign(t.file).metrics
    except RpoError:  # a table without its file (copied alone): no envelope section
        return {}
    return {m.name: m.summary for m in metrics if m.summary and m.name in t.columns}


def condition_metrics(t) -> list[str]:
    """The table's metrics that are scenario conditions, in the file's order.

    Parameters
    ----------
    t : CampaignTable
        The campaign's table.
    """
    from rpo.systems.reports.common import CONDITION_KEYS

    return [name for name, key in summary_keys(t).items() if key in CONDITION_KEYS]


def pooled_rate(t, events: str, trials: str) -> tuple[int, int]:
    """Sum of one count metric over another, over the finished runs.

    Parameters
    ----------
    t : CampaignTable
        The campaign's table.
    events, trials : str
        Metric names, e.g. false-reliable and reliable measurements per run.

    Returns
    -------
    (int, int)
        Total events and total trials.
    """
    ok = t.columns["status"] == "ok"
    e, n = t.columns[events].astype(float)[ok], t.columns[trials].astype(float)[ok]
    keep = np.isfinite(e) & np.isfinite(n)
    return int(e[keep].sum()), int(n[keep].sum())


def bin_label(lo: float, hi: float) -> str:
    """``"6-11.7"``: a bin's edges to 3 digits (a round-off 4e-15 reads 0)."""
    return "-".join("0" if abs(x) < 1e-9 else f"{x:.3g}" for x in (lo, hi))


def envelope_lines(t, wilson) -> list[str]:
    """Markdown of the envelope section ([] for a campaign without conditions).

    Parameters
    ----------
    t : CampaignTable
        The campaign's table.
    wilson : callable
        ``wilson(k, n) -> (low, high)``, the report's interval.
    """
    conditions = condition_metrics(t)
    if not conditions:
        return []
    lines = ["## Envelope", ""]
    by_key = {key: name for name, key in summary_keys(t).items()}
    if "false_reliable" in by_key and "measurements_reliable" in by_key:
        k, n = pooled_rate(t, by_key["false_reliable"], by_key["measurements_reliable"])
        lo, hi = wilson(k, n) if n else (float("nan"), float("nan"))
        lines += [f"**False-reliable rate: {k}/{n} = {100 * k / max(n, 1):.2f} %** of the reliable "
                  f"measurements had an attitude error above 5 deg (95 % Wilson interval "
                  f"{100 * lo:.2f} % to {100 * hi:.2f} %; issue 11's target <= 0.5 %).", ""]
    lines += ["Success rate (passed / runs) per bin of each dispersed dimension, bins of equal width:", ""]
    ok = t.columns["passed"].astype(bool)
    for name in conditions:
        bins = rate_bins(t.columns[name].astype(float), ok)
        unit = t.units.get(name, "")
        cells = ", ".join(f"{bin_label(lo, hi)}: {k}/{n}" for lo, hi, k, n in bins)
        lines.append(f"- `{name}`{f' [{unit}]' if unit else ''}: {cells}")
    return lines + ["", "![success rate against each dimension](figures/success_rate.png)", ""]
