"""After-run reports (summary text and figures) per system name.

A report has a writer ``write(structure, result, out_dir, observers)`` that
puts ``summary.txt``/``summary.json`` and PNG figures into ``out_dir``, and
optionally an ``observers(structure)`` factory for what it needs to watch
during the run (e.g. the camera images of Fig. 14). Systems without a report
just keep their ``results.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Report:
    write: Callable
    observers: Callable = lambda structure: []


REPORTS: dict[str, Report] = {}


def register(system_name: str, observers: Callable | None = None):
    """Decorator: make ``fn`` the report writer of systems called ``system_name``."""
    def wrap(fn: Callable) -> Callable:
        REPORTS[system_name] = Report(fn, observers or (lambda structure: []))
        return fn
    return wrap


def report_for(system_name: str) -> Report | None:
    """The report of a system, importing the report modules on first use."""
    import rpo.systems.scenario_reports  # noqa: F401  (registers the reports)

    return REPORTS.get(system_name)
