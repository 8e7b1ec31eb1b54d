"""The paper's evaluation: ground truth from meshes, ROC and AUC per clip pair, the report.

* :mod:`~.groundtruth` — mesh-vertex distances and their binary classification (paper §5.2);
* :mod:`~.roc` — ROC curves and AUCs over a pair's cells;
* :mod:`~.published` — the paper's own figures, for comparison only;
* :mod:`~.config` — every parameter of an evaluation;
* :mod:`~.run` — stage the motions in the virtual studio, detect, triangulate, score;
* :mod:`~.measures` — triangulation, scores, AUCs, joint errors and swaps, shared by all parts;
* :mod:`~.render` and :mod:`~.compare` — render the dressed performer, detect with the pose
  model, compare with simulated detections of the same cameras;
* :mod:`~.sweep` — how many cameras: joint error, swaps and AUC against camera count and spread;
* :mod:`~.figures` and :mod:`~.report` — figures, ``metrics.json`` and Table-1-style tables.

It drives :mod:`fvvgraph.studio` (which never imports it). Names are imported lazily.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "Evaluation": "run",
    "EvaluationConfig": "config",
    "evaluate": "run",
    "mean_auc": "measures",
    "pair_aucs": "measures",
    "auc": "roc",
    "roc_curve": "roc",
    "ground_truth_distances": "groundtruth",
    "PAPER_AUC": "published",
    "PAPER_TABLE": "published",
    "metrics_document": "report",
    "table_html": "report",
    "table_markdown": "report",
    "write_report": "report",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
