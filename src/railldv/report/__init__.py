"""Self-contained HTML reports and the files written beside them."""

from railldv.report.html import Report

__all__ = ["Report"]
