"""Reports written from evaluations: ``metrics.json``, Table-1-style tables, figures.

The code lives in :mod:`fvvgraph.evaluation` (its :mod:`~fvvgraph.evaluation.report` and
:mod:`~fvvgraph.evaluation.published`); these names stay importable from here.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "PAPER_AUC": "fvvgraph.evaluation.published",
    "PAPER_TABLE": "fvvgraph.evaluation.published",
    "metrics_document": "fvvgraph.evaluation.report",
    "table_html": "fvvgraph.evaluation.report",
    "table_markdown": "fvvgraph.evaluation.report",
    "write_report": "fvvgraph.evaluation.report",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
