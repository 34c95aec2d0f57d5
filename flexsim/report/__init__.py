"""Self-contained HTML pages: the report of a run (``flexsim report``) and of a study.

``write_report(results, output=None, scale=1.0)`` writes one page with the run's summary,
its 3D animation, interactive plots of every recorded signal and the SID summary of each
flexible body (``docs/report.md``). plotly.js, shipped inside the ``plotly`` package, is
inlined: the page opens offline in any browser. Importing this package imports nothing
heavy; plotly is imported by the functions that write a page.
"""

__all__ = ["ReportResult", "write_report", "default_report_path"]

from flexsim._lazy import lazy_getattr

_LAZY = {"ReportResult": ".run", "write_report": ".run", "default_report_path": ".run"}


__getattr__ = lazy_getattr(__name__, _LAZY)
