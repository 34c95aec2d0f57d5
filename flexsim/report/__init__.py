"""Self-contained HTML pages: the report of a run (``flexsim report``) and of a study.

``write_report(results, output=None, scale=1.0)`` writes one page with the run's summary,
its 3D animation, interactive plots of every recorded signal and the SID summary of each
flexible body (``docs/report.md``). plotly.js, shipped inside the ``plotly`` package, is
inlined: the page opens offline in any browser. Importing this package imports nothing
heavy; plotly is imported by the functions that write a page.
"""

__all__ = ["ReportResult", "write_report", "default_report_path"]

_LAZY = {"ReportResult": ".run", "write_report": ".run", "default_report_path": ".run"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
