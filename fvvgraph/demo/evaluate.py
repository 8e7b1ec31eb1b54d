"""Demo step: the virtual studio and the paper's own measure (ROC/AUC against ground truth)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["step"]


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    """Run ``fvvgraph evaluate`` at its default size into ``out/evaluate``."""
    from fvvgraph.evaluation.report import PAPER_AUC, write_report
    from fvvgraph.evaluation.run import EvaluationConfig, evaluate, mean_auc

    config = EvaluationConfig()
    with progress("virtual studio", None) as advance:
        evaluation = evaluate(config, progress=lambda stage, n: advance(n))
    folder = out / "evaluate"
    written = write_report(evaluation, folder)
    means = {
        preset: {"self_similarity": mean_auc(aucs, self_only=True),
                 "all_pairs": mean_auc(aucs, self_only=False)}
        for preset, aucs in evaluation.auc.items()
    }
    return {"report": str(folder), "files": [p.name for p in written],
            "mean_auc": means,
            "paper": {"self_similarity": PAPER_AUC["self_auc_mean"],
                      "all_pairs": PAPER_AUC["all_pairs_auc_mean"]}}
