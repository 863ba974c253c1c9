"""One campaign run: apply the drawn values, run through ``rpo.run``, verify, measure.

:func:`run_case` takes a JSON-able case (what the driver sends a worker) and
returns the run's table row; it never raises for a failed run: an FMU error,
a NaN metric or a dispersion that did not reach its FMU become
``status = "failed"`` with a one-line ``reason``.

The read-back check (the Basilisk #1164 lesson: dispersions that were never
applied, and no test saw it): every dispersed variable is read back from its
FMU through the master's read-only view after the component's first step
(parameters are ``fixed``, so that is the value it was initialised with) and
compared, exactly, with the drawn value.
"""

from __future__ import annotations

import hashlib
import math
import os
import shlex
import socket
import time
from pathlib import Path
from typing import Any, Mapping

from rpo.errors import RpoError
from rpo.systems.campaign.metrics import evaluate, judge, recorded_columns
from rpo.systems.campaign.spec import Campaign, parse_campaign
from rpo.systems.master.observers import Observer

__all__ = ["run_case", "blank_row", "to_settings", "command_line", "ReadBack", "READBACK", "PASS"]

READBACK = "readback:"  # prefix of the read-back columns
PASS = "pass:"  # prefix of the criteria columns
_REASON_CHARS = 400  # one line in a table cell, not a traceback
_campaigns: dict[str, Campaign] = {}


class ReadBack(Observer):
    """Read given variables of each component once, after its first step.

    Parameters
    ----------
    columns : sequence of str
        Flat ``"component.variable"`` names.
    """

    def __init__(self, columns) -> None:
        self.pending: dict[str, list[str]] = {}
        for col in columns:
            comp, var = col.split(".", 1)
            self.pending.setdefault(comp, []).append(var)
        self.values: dict[str, Any] = {}

    def on_step(self, component, t_end, view):
        names = self.pending.pop(component, None)
        if names:
            for var, value in zip(names, view.get(*names)):
                self.values[f"{component}.{var}"] = value


def to_settings(values: Mapping[str, Any]) -> dict[str, Any]:
    """The ``rpo.run(set=...)`` mapping of a run's flat drawn values (one entry per FMI scalar)."""
    return dict(values)


def command_line(campaign: Campaign, values: Mapping[str, Any]) -> str:
    """The ``rpo run`` line that repeats one run (vectors as comma lists, exact reprs)."""
    args = ["rpo", "run", campaign.system]
    if campaign.stop_time is not None:
        args += ["--stop-time", repr(float(campaign.stop_time))]
    if campaign.output_interval is not None:
        args += ["--output-interval", repr(float(campaign.output_interval))]
    sets = {k: v for k, v in campaign.set.items()}
    for d in campaign.dispersions:
        elements = [values[c] for c in d.columns]
        sets[d.target] = elements if len(d.columns) > 1 or d.columns[0] != d.target else elements[0]
    for target, value in sets.items():
        items = value if isinstance(value, list) else [value]
        args += ["--set", f"{target}=" + ",".join(_literal(v) for v in items)]
    return " ".join(shlex.quote(a) for a in args)


def _literal(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v) if isinstance(v, int) else repr(float(v))


def campaign_of(case: Mapping[str, Any]) -> Campaign:
    """The campaign a case belongs to (parsed once per process)."""
    key = hashlib.sha256(case["text"].encode()).hexdigest()
    if key not in _campaigns:
        _campaigns[key] = parse_campaign(case["text"], case["base_dir"], case["name"])
    return _campaigns[key]


def run_case(case: Mapping[str, Any]) -> dict[str, Any]:
    """Run one case and return its table row.

    Parameters
    ----------
    case : mapping
        ``index``, ``seed``, ``values`` (flat drawn values), ``command``,
        ``text``/``base_dir``/``name`` (the campaign file), ``fmu_dir`` (the
        campaign's FMU snapshot),
        ``out_dir`` (the per-run folder, or None) and ``keep``.

    Returns
    -------
    dict
        The row: see ``docs/campaigns.md``, *Result table*.
    """
    import rpo

    campaign, values = campaign_of(case), dict(case["values"])
    row = blank_row(case, campaign)
    settings = {**campaign.set, **to_settings(values)}
    keep, out = case.get("keep", "summary"), case.get("out_dir")
    readback = ReadBack(values)
    t0 = time.perf_counter()
    try:
        # build=False: the campaign's FMU snapshot is never rebuilt under a running campaign
        structure = rpo.load_system(campaign.system, fmu_dir=case.get("fmu_dir"), build=False)
        result = rpo.run(structure, stop_time=campaign.stop_time, set=settings,
                         out=out if keep != "summary" else None, observers=[readback],
                         report=campaign.report or keep == "all", output_interval=campaign.output_interval,
                         warm_kernels=False,  # the workers use every core already: no compile helpers
                         record=None if keep != "summary" or campaign.report else recorded_columns(campaign.metrics))
    except RpoError as exc:
        row.update(_read_back(readback, values), reason=_one_line(str(exc)), wall_time=time.perf_counter() - t0)
        return row
    except Exception as exc:  # noqa: BLE001 - a bug in one run must not stop the campaign
        row.update(reason=_one_line(f"{type(exc).__name__}: {exc}"), wall_time=time.perf_counter() - t0)
        return row
    row["wall_time"] = time.perf_counter() - t0
    row.update(_read_back(readback, values))
    row["reason"] = _mismatch(readback.values, values)
    metrics = evaluate(campaign.metrics, result.column, result.time, result.summary)
    row.update(metrics)
    nan = [k for k, v in metrics.items() if not math.isfinite(v)]
    if not row["reason"] and nan:
        row["reason"] = f"metric {nan[0]} is {metrics[nan[0]]} (of {len(nan)} non-finite)"
    verdicts, violation = judge(metrics, campaign.criteria)
    row.update({PASS + k: v for k, v in verdicts.items()})
    row["status"] = "failed" if row["reason"] else "ok"
    row["passed"] = row["status"] == "ok" and all(verdicts.values())
    if row["status"] == "ok" and not row["passed"]:
        row["reason"] = violation  # not a failure: why it did not pass
    return row


def blank_row(case: Mapping[str, Any], campaign: Campaign, status: str = "failed", reason: str = "",
              wall_time: float | None = None) -> dict[str, Any]:
    """The row of a run that produced nothing (yet): drawn values, nulls, not passed."""
    values = case["values"]
    row: dict[str, Any] = {"index": case["index"], "seed": case["seed"], **values}
    row.update({READBACK + c: None for c in values})
    row.update({m.name: None for m in campaign.metrics})
    row.update({PASS + c.metric: False for c in campaign.criteria})
    row.update(passed=False, status=status, reason=_one_line(reason), command=case["command"],
               wall_time=wall_time, worker=f"{socket.gethostname()}:{os.getpid()}")
    return row


def _read_back(readback: ReadBack, values: Mapping[str, Any]) -> dict[str, Any]:
    return {READBACK + c: readback.values.get(c) for c in values}


def _mismatch(read: Mapping[str, Any], drawn: Mapping[str, Any]) -> str:
    """The first drawn value that its FMU does not hold, as one line ("" when all match)."""
    for col, want in drawn.items():
        got = read.get(col)
        if got is None:
            return f"read-back: {col} was not read back from its FMU (drawn {want!r})"
        # exact: an FMI Real is a double, so a value that arrived comes back bit for bit
        same = got == want or (isinstance(want, float) and math.isnan(want) and math.isnan(got))
        if not same:
            return f"read-back mismatch: {col} drawn {want!r}, the FMU holds {got!r}"
    return ""


def _one_line(text: str) -> str:
    line = " ".join(text.split())
    return line if len(line) <= _REASON_CHARS else line[:_REASON_CHARS - 3] + "..."


def case_folder(out_dir: str | Path, index: int) -> Path:
    """The per-run folder of run ``index`` (``runs/00042``)."""
    return Path(out_dir) / "runs" / f"{index:05d}"
