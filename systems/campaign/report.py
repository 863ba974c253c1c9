"""The campaign report: ``report.md`` and PNG figures beside ``campaign.parquet``.

What a team reads in the morning: the success rate with its 95 % Wilson
interval, why runs failed, percentiles of every metric, histograms, each
metric against each dispersed input (failures marked) and the worst cases
with the commands that repeat them. ``rpo campaign`` writes it at the end;
for an existing table::

    rpo campaign-report out/campaigns/<name>
    python -m rpo.systems.campaign.report out/campaigns/<name>
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rpo.errors import RpoError
from rpo.systems.campaign.errors import CampaignError
from rpo.systems.campaign.envelope import condition_metrics, envelope_lines
from rpo.systems.campaign.plots import histograms, label, scatter, success_rate
from rpo.systems.campaign.table import read_table

__all__ = ["wilson_interval", "percentiles", "CampaignTable", "load", "worst_cases", "write_report", "main"]

Z_95 = 1.959963984540054  # two-sided 95 % normal quantile, scipy.stats.norm.ppf(0.975)
QUANTILES = (0, 5, 50, 95, 99, 100)  # [%] of the percentile table


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n``.

    Unlike the normal (Wald) interval it stays inside [0, 1] and is not
    empty at ``k = 0`` or ``k = n``, the usual case of a good campaign.

    Parameters
    ----------
    k : int
        Successes, ``0 <= k <= n``.
    n : int
        Trials, ``n >= 1``.
    z : float
        Normal quantile of the confidence level (default 95 %).

    Returns
    -------
    (float, float)
        Lower and upper bound of the success probability.

    References
    ----------
    E. B. Wilson, "Probable inference, the law of succession, and
    statistical inference", J. Am. Stat. Assoc. 22 (1927) 209-212.
    """
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"wilson_interval needs 0 <= k <= n and n >= 1, got k={k}, n={n}")
    p, z2 = k / n, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def percentiles(values: np.ndarray, quantiles=QUANTILES) -> list[float]:
    """Percentiles of the finite values (NaN each when there are none).

    Parameters
    ----------
    values : (N,) ndarray
        One metric over the runs (NaN where a run has no value).
    quantiles : sequence of float
        Percent points, 0..100.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return [float(np.percentile(v, q)) if v.size else math.nan for q in quantiles]


@dataclass(frozen=True)
class CampaignTable:
    """A campaign's rows as numpy columns, with what the file said about them."""

    name: str
    system: str
    columns: dict[str, np.ndarray]
    dispersed: list[str]
    metrics: list[str]
    criteria: dict[str, dict]
    seeds: list[str] = field(default_factory=list)  # dispersed noise seeds: not plotted against
    units: dict[str, str] = field(default_factory=dict)
    file: str = ""
    runs: int = 0  # the campaign's run count (its --runs): a Latin hypercube depends on it

    def __len__(self) -> int:
        return len(self.columns["index"])


def load(path: str | Path, units: bool = True) -> CampaignTable:
    """Read a campaign folder (or its ``campaign.parquet``) for the report.

    Parameters
    ----------
    path : str or Path
        The folder ``rpo campaign`` wrote, or its table.
    units : bool
        Look the units up in the system's FMUs (skipped when they cannot be read).

    Returns
    -------
    CampaignTable
    """
    table, meta = read_table(path)
    import pyarrow.types as types

    cols = {}
    for name in table.column_names:
        col, values = table.column(name), table.column(name).to_pylist()
        if name in ("index", "seed"):
            cols[name] = np.array(values, dtype=np.int64)
        elif types.is_floating(col.type) or types.is_integer(col.type):
            # nulls (a run that failed before the value existed) become NaN
            cols[name] = np.array([math.nan if v is None else v for v in values], dtype=float)
        else:
            cols[name] = np.array(values, dtype=object)
    cols["passed"] = np.array([bool(v) for v in cols["passed"]])
    system, text = meta.get("system", "?"), meta.get("file", "")
    metrics = [m for m in meta.get("metrics", []) if m in cols]
    return CampaignTable(name=meta.get("name", Path(path).name), system=system, columns=cols,
                         dispersed=[c for c in meta.get("dispersed", []) if c in cols], metrics=metrics,
                         criteria=meta.get("criteria", {}), seeds=_seed_columns(text),
                         units=_units(system, text, meta.get("dispersed", [])) if units else {}, file=text,
                         runs=int(meta.get("runs", len(cols["index"]))))


def _seed_columns(text: str) -> list[str]:
    from rpo.systems.campaign.spec import parse_campaign

    try:
        return [d.target for d in parse_campaign(text).dispersions if d.kind == "seed"]
    except RpoError:
        return []


def _units(system: str, text: str, dispersed: list[str]) -> dict[str, str]:
    """Units of the dispersed columns and metrics, from the FMUs' ``"[unit] ..."`` descriptions."""
    from rpo.systems.campaign.spec import parse_campaign

    try:
        from fmpy import read_model_description

        from rpo.systems.api import load_system
        from rpo.systems.reports.common import SUMMARY_UNITS

        structure = load_system(system, build=False)
        described = {}
        for comp in structure.components:
            for v in read_model_description(str(comp.fmu)).modelVariables:
                m = re.match(r"\[([^\]]*)\]", v.description or "")
                if m:
                    described[f"{comp.name}.{v.name}"] = m[1]
        metrics = parse_campaign(text).metrics
    except Exception:  # noqa: BLE001 - a report without units beats no report (FMUs may be elsewhere)
        return {}
    units = {c: described[c] for c in dispersed if c in described}
    for m in metrics:
        if m.column is not None:
            units[m.name] = described.get(m.column, described.get(m.column + "[1]", ""))
        elif m.summary:  # the reports' summary keys carry their units in one table
            units[m.name] = SUMMARY_UNITS.get(m.summary, "")
    return units


def _margin(t: CampaignTable) -> np.ndarray:
    """Smallest relative distance of each run to a criterion bound (negative: outside)."""
    margin = np.full(len(t), np.inf)
    for name, bounds in t.criteria.items():
        v = t.columns[name].astype(float)
        for key, sign in (("max", 1.0), ("min", -1.0)):
            b = bounds.get(key)
            if b is None:
                continue
            scale = abs(b) or (np.nanstd(v) or 1.0)  # bound 0: the metric's spread
            margin = np.fmin(margin, sign * (b - v) / scale)
    return margin


def worst_cases(t: CampaignTable, n: int = 10) -> list[int]:
    """Row positions of the ``n`` worst runs.

    Failed and timed-out runs come first, then runs outside a criterion,
    then the passed runs nearest a bound. Without criteria, the largest
    value of the first metric is worst.

    Parameters
    ----------
    t : CampaignTable
        The campaign's table.
    n : int
        How many.
    """
    ok = t.columns["status"] == "ok"
    if t.criteria:
        badness = -_margin(t)
    elif t.metrics:
        badness = t.columns[t.metrics[0]].astype(float)
    else:
        badness = np.zeros(len(t))
    badness = np.where(np.isnan(badness), np.inf, badness)
    order = np.lexsort((t.columns["index"], -badness, t.columns["passed"], ok))
    return [int(i) for i in order[:n]]


def write_report(folder: str | Path, campaign_file: str | Path | None = None, n_worst: int = 10) -> Path:
    """Write ``report.md`` and its figures into a campaign's folder.

    Parameters
    ----------
    folder : str or Path
        The folder holding ``campaign.parquet`` (or its parts).
    campaign_file : str or Path, optional
        The campaign file, for the ``rpo campaign FILE --rerun K`` lines
        (default: the copy ``campaign.toml`` in ``folder``).
    n_worst : int
        Worst cases listed.

    Returns
    -------
    Path
        ``folder/report.md``.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise CampaignError(f"{folder}: no campaign table here (not a folder)")
    t = load(folder)
    figures = folder / "figures"
    figures.mkdir(exist_ok=True)
    lines = _outcome(t) + _failures(t) + _metric_table(t)
    hist = histograms(t, figures / "histograms.png")
    if hist:
        lines += ["## Histograms", "", f"![metric histograms](figures/{hist.name})", ""]
    # scenario conditions (prior error angle, range ...) summarise the raw dispersed columns: plot against them
    conditions = condition_metrics(t)
    inputs = conditions or [c for c in t.dispersed if c not in t.seeds]
    if success_rate(t, inputs, figures / "success_rate.png", wilson_interval):
        lines += envelope_lines(t, wilson_interval) or [
            "## Success rate against the dispersed inputs", "", "![success rate](figures/success_rate.png)", ""]
    outcomes = [m for m in t.metrics if m not in conditions]
    if outcomes and inputs:
        lines += ["## Metrics against the dispersed inputs", "",
                  "Blue: passed; orange: finished outside a criterion; red cross in the grey strip at the "
                  "bottom: failed or timed out (no metric). Dashed: criteria bounds. Noise seeds are not plotted.",
                  ""]
    for m in outcomes:
        png = scatter(t, m, inputs, figures / f"scatter_{m}.png")
        if png:
            lines += [f"![{m} against the inputs](figures/{png.name})", ""]
    rerun = f"rpo campaign {campaign_file or folder / 'campaign.toml'} --out {folder} --runs {t.runs} --rerun"
    lines += _worst(t, rerun, n_worst)
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _outcome(t: CampaignTable) -> list[str]:
    n, status = len(t), t.columns["status"]
    passed = int(t.columns["passed"].sum())
    lo, hi = wilson_interval(passed, n) if n else (math.nan, math.nan)
    counts = {s: int((status == s).sum()) for s in ("ok", "failed", "timeout")}
    wall = t.columns["wall_time"].astype(float)
    rows = [("passed", passed), ("finished outside a criterion", counts["ok"] - passed),
            ("failed (FMU error, NaN, read-back)", counts["failed"]), ("timed out", counts["timeout"])]
    return [f"# Campaign `{t.name}`", "", f"System `{t.system}`, {n} runs.", "",
            f"**Success rate: {passed}/{n} = {100 * passed / max(n, 1):.1f} %** "
            f"(95 % Wilson interval {100 * lo:.1f} % to {100 * hi:.1f} %).", "",
            "| outcome | runs | share |", "|---|---:|---:|",
            *(f"| {k} | {v} | {100 * v / max(n, 1):.1f} % |" for k, v in rows), "",
            f"Wall time per run: median {np.nanmedian(wall):.2f} s, max {np.nanmax(wall):.2f} s, "
            f"total {np.nansum(wall):.0f} s over {len(set(t.columns['worker']))} worker process(es).", ""]


def _failures(t: CampaignTable) -> list[str]:
    bad = t.columns["status"] != "ok"
    if not bad.any():
        return []
    # group reasons that differ only in their numbers (times, values)
    groups = Counter(re.sub(r"[-+]?\d[\d.e+-]*", "#", r) for r in t.columns["reason"][bad])
    example = {re.sub(r"[-+]?\d[\d.e+-]*", "#", r): r for r in t.columns["reason"][bad]}
    lines = ["## Why runs failed", "", "| runs | reason (an example) |", "|---:|---|"]
    lines += [f"| {k} | {_cell(example[g])} |" for g, k in groups.most_common(10)]
    return lines + [""]


def _metric_table(t: CampaignTable) -> list[str]:
    if not t.metrics:
        return []
    head = " | ".join(f"p{q}" if 0 < q < 100 else ("min" if q == 0 else "max") for q in QUANTILES)
    lines = ["## Metrics", "", "Over the runs that finished (status ok).", "",
             f"| metric | unit | criterion | runs | {head} | mean |",
             "|---|---|---|---:|" + "---:|" * (len(QUANTILES) + 1)]
    ok = t.columns["status"] == "ok"
    for m in t.metrics:
        v = t.columns[m].astype(float)[ok]
        finite = v[np.isfinite(v)]
        c = t.criteria.get(m, {})
        crit = " and ".join(f"{'>=' if k == 'min' else '<='} {c[k]:g}" for k in ("min", "max") if c.get(k) is not None)
        cells = " | ".join(f"{x:.4g}" for x in percentiles(v))
        mean = f"{finite.mean():.4g}" if finite.size else "nan"
        lines.append(f"| `{m}` | {t.units.get(m, '') or ''} | {crit or '-'} | {finite.size} | {cells} | {mean} |")
    return lines + [""]


def _worst(t: CampaignTable, rerun: str, n: int) -> list[str]:
    lines = ["## Worst cases", "", "Failed runs first, then runs outside a criterion, then the passed runs "
             "nearest a bound. Each repeats with either command.", ""]
    for i in worst_cases(t, n):
        k = int(t.columns["index"][i])
        values = ", ".join(f"`{m}` = {t.columns[m][i]:.4g}" + (f" {t.units[m]}" if t.units.get(m, "1") != "1" else "")
                           for m in t.metrics if np.isfinite(t.columns[m][i]))
        reason = t.columns["reason"][i]
        lines += [f"### Run {k}: {t.columns['status'][i]}{'' if t.columns['passed'][i] else ', not passed'}", "",
                  f"- metrics: {values or 'none'}", *([f"- why: {_cell(reason)}"] if reason else []), "", "```",
                  f"{rerun} {k}", str(t.columns["command"][i]), "```", ""]
    return lines


def _cell(text) -> str:
    return str(text or "").replace("|", "\\|")


def _configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("folder", type=Path, help="the campaign's folder (holding campaign.parquet or parts/)")
    p.add_argument("--campaign-file", default=None, help="the campaign file named in the rerun commands")
    p.add_argument("--worst", type=int, default=10, help="worst cases listed (default 10)")
    return p


def _cmd(args) -> int:
    print(f"rpo: wrote {write_report(args.folder, args.campaign_file, args.worst)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m rpo.systems.campaign.report DIR``: the report of an existing campaign."""
    args = _configure(argparse.ArgumentParser(prog="python -m rpo.systems.campaign.report")).parse_args(argv)
    try:
        return _cmd(args)
    except RpoError as exc:
        print(f"rpo: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
