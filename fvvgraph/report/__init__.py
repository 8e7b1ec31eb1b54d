"""Reports written from evaluations: ``metrics.json``, Table-1-style tables, figures."""

from __future__ import annotations

from fvvgraph.report.evaluation import (
    PAPER_AUC,
    PAPER_TABLE,
    metrics_document,
    table_html,
    table_markdown,
    write_report,
)

__all__ = [
    "PAPER_AUC",
    "PAPER_TABLE",
    "metrics_document",
    "table_html",
    "table_markdown",
    "write_report",
]
