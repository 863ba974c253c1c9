"""After-run reports: summary text and the paper's figures, per system.

One module per job, each importing only those below it (an import-linter
contract in ``pyproject.toml`` keeps the order, so no import circle):

* :mod:`.registry` - ``REPORTS``, system name -> :class:`~.registry.Report`,
  written out in one place, and :func:`~.registry.report_for`;
* :mod:`.proximity`, :mod:`.motion`, :mod:`.free_drift` - one report each;
* :mod:`.images` - the observer that keeps camera images during a run;
  :mod:`.fig14` - the figure drawn from them (Fig. 14 / Fig. 7);
* :mod:`.common` - result columns, summary files, the figure backend.

Nothing registers itself as a side effect of an import: :data:`REPORTS`
is a plain dict written in :mod:`.registry`, re-exported here.
"""

from rpo.systems.reports.registry import REPORTS, Report, report_for

__all__ = ["REPORTS", "Report", "report_for"]
