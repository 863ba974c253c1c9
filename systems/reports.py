"""After-run reports (summary text and figures) per system name.

A report is ``fn(structure, result, out_dir)``; it writes ``summary.txt`` (and
``summary.json``) plus PNG figures into ``out_dir``. Systems without a report
just keep their ``results.csv``.
"""

from __future__ import annotations

from typing import Callable

REPORTS: dict[str, Callable] = {}


def register(system_name: str):
    """Decorator: make ``fn`` the report of systems called ``system_name``."""
    def wrap(fn: Callable) -> Callable:
        REPORTS[system_name] = fn
        return fn
    return wrap


def report_for(system_name: str) -> Callable | None:
    """The report of a system, importing the report modules on first use."""
    import systems.scenario_reports  # noqa: F401  (registers the reports)

    return REPORTS.get(system_name)
