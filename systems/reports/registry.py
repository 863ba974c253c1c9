"""The reports of the shipped systems, by system name, in one table.

A report has a writer ``write(structure, result, out_dir, observers)`` that
puts ``summary.txt``/``summary.json`` and PNG figures into ``out_dir``, and an
``observers(structure)`` factory for what it must watch during the run (the
camera images of Fig. 14). Systems without a report keep their
``results.csv`` only. A new report is one module in this package and one
line in :data:`REPORTS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from rpo.systems.reports.free_drift import free_drift_report
from rpo.systems.reports.images import image_grabbers, with_grabbed_images
from rpo.systems.reports.motion import motion_report
from rpo.systems.reports.nutating import image_observers, nutating_report
from rpo.systems.reports.proximity import proximity_report
from rpo.systems.reports.replay import replay_report
from rpo.systems.reports.truth_loop import truth_loop_report


def no_observers(structure) -> list:
    """Observer factory of a report that needs only the recorded results."""
    return []


@dataclass(frozen=True)
class Report:
    """A system's after-run report.

    Attributes
    ----------
    write : callable
        ``write(structure, result, out_dir, observers)``; writes the summary
        and figures into ``out_dir``.
    observers : callable
        ``observers(structure) -> list`` of observers to attach to the run;
        ``write`` receives them afterwards.
    """

    write: Callable
    observers: Callable = no_observers


REPORTS: dict[str, Report] = {
    "proximity": Report(with_grabbed_images(proximity_report), image_grabbers),
    "motion_estimation": Report(with_grabbed_images(motion_report), image_grabbers),
    "motion_estimation_long": Report(with_grabbed_images(motion_report), image_grabbers),
    "free_drift": Report(free_drift_report),
    "truth_loop": Report(truth_loop_report),
    "nutating_follow": Report(with_grabbed_images(nutating_report), image_observers),
    "nutating_follow_truth": Report(truth_loop_report),
    "replay": Report(replay_report),
}


def report_for(system_name: str) -> Report | None:
    """The report of a system.

    Parameters
    ----------
    system_name : str
        The ``ssd:SystemStructureDescription`` name, e.g. ``"proximity"``.

    Returns
    -------
    Report or None
        ``None`` for a system without a report.
    """
    return REPORTS.get(system_name)
