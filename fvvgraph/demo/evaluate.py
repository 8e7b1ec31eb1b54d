"""Demo step: the virtual studio and the paper's own measure (ROC/AUC against ground truth)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph.demo.summary import Section, Table

__all__ = ["section", "step"]


#: The stress run beside the default one: a spring-lagged skirt on the ground-truth mesh and 20 %
#: gross 2D outliers on top of the error model, on fewer cameras to stay brief (``fvvgraph
#: evaluate --secondary skirt --outliers 0.2`` runs it on 50). The clips keep the paper's lengths:
#: at half of them the motion rules find no start and no stop.
STRESS: dict[str, Any] = {"secondary": "skirt", "outlier": 0.2, "length_scale": 1.0,
                          "n_cameras": 24}

#: Render and detect as ``fvvgraph evaluate --render`` does: the dressed MakeHuman performer in
#: walk forward, start and stop (at the paper's lengths: shorter ones hold no start or stop),
#: drawn from 8 cameras spread evenly around the rig and detected by the default pose model; the
#: rig is the stress run's 24 cameras (``--render`` draws its 8 from 50) so the simulated part
#: stays brief.
RENDER: dict[str, Any] = {"kinds": ("walk_forward", "start_walking", "stop_walking"),
                          "length_scale": 1.0, "n_cameras": 24, "render": 8}


#: What each figure of the report shows (:mod:`fvvgraph.evaluation.figures`), by file name.
_FIGURES = {
    "fig4_heatmaps.png": "per clip, the ground truth, its classification and the detector's "
                         "score (the paper's Figure 4)",
    "fig5_window_sweep.png": "a self-similarity filtered with windows 0 to 4 (Figure 5)",
    "fig6_roc.png": "self-similarity ROC curves of every clip, per preset (Figure 6)",
    "auc_vs_noise.png": "mean AUCs against the 2D noise level",
    "auc_vs_window.png": "mean AUCs against the temporal window",
    "errors2d_real_vs_simulated.png": "the 2D error model against the real detections it was "
                                      "fitted on",
}


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    """Run ``fvvgraph evaluate`` at its default size into ``out/evaluate``, then the stress
    run (:data:`STRESS`) into ``out/evaluate/stress`` and render and detect (:data:`RENDER`)
    into ``out/evaluate/render`` (with ``rendered_keypoints.png``: a front, a side and a back
    frame with the keypoints found)."""
    from fvvgraph.evaluation.config import EvaluationConfig
    from fvvgraph.evaluation.report import PAPER_AUC, write_report
    from fvvgraph.evaluation.run import evaluate

    config = EvaluationConfig()
    with progress("virtual studio", None) as advance:
        evaluation = evaluate(config, progress=lambda stage, n: advance(n))
    folder = out / "evaluate"
    written = write_report(evaluation, folder)
    stress_config = EvaluationConfig(
        secondary=STRESS["secondary"], length_scale=STRESS["length_scale"],
        n_cameras=STRESS["n_cameras"],
        detection={"error_model": "bundled", "outlier": STRESS["outlier"]})
    with progress("virtual studio: skirt, 20 % outliers", None) as advance:
        stressed = evaluate(stress_config, progress=lambda stage, n: advance(n))
    write_report(stressed, folder / "stress")
    render_config = EvaluationConfig(kinds=RENDER["kinds"], length_scale=RENDER["length_scale"],
                                     n_cameras=RENDER["n_cameras"], render=RENDER["render"])
    with progress("virtual studio: render and detect", None) as advance:
        rendered = evaluate(render_config, progress=lambda stage, n: advance(n))
    write_report(rendered, folder / "render")
    return {"report": str(folder), "files": [p.name for p in written],
            "mean_auc": _means(evaluation),
            "paper": {"self_similarity": PAPER_AUC["self_auc_mean"],
                      "all_pairs": PAPER_AUC["all_pairs_auc_mean"]},
            "stress": {**STRESS, "report": str(folder / "stress"),
                       "mean_auc": _means(stressed)},
            "render": {**RENDER, "report": str(folder / "render"),
                       "frames": str(folder / "render" / "rendered_keypoints.png"),
                       "modes": _render_means(rendered)}}


def _render_means(evaluation: Any) -> dict[str, dict[str, Any]]:
    """Per preset and mode (rendered, simulated): the mean AUCs of the render subset, its
    median joint error and the shares of joints missing and of left/right pairs swapped."""
    keys = ("self_auc_mean", "all_pairs_auc_mean", "median_joint_error_mm",
            "missing_joint_fraction", "left_right_swapped_fraction")
    return {preset: {mode: {key: d[key] for key in keys}
                     for mode, d in modes.items()}
            for preset, modes in evaluation.render["presets"].items()}


def _means(evaluation: Any) -> dict[str, dict[str, float | None]]:
    from fvvgraph.evaluation.measures import mean_auc

    return {preset: {"self_similarity": mean_auc(aucs, self_only=True),
                     "all_pairs": mean_auc(aucs, self_only=False)}
            for preset, aucs in evaluation.auc.items()}


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    folder = Path(result["report"])
    paper = result["paper"]

    def aucs(means: dict[str, dict[str, Any]]) -> list[tuple[Any, ...]]:
        return [(preset, m["self_similarity"], m["all_pairs"]) for preset, m in means.items()]

    stress, render = result["stress"], result["render"]
    return Section(
        "The paper's evaluation in the virtual studio",
        "Staged motions seen by simulated cameras with the 2D errors of real detections; the "
        "AUC of each detector against the mesh ground truth (the paper's Table 1). The stress "
        f"run adds a {stress['secondary']} and {100 * stress['outlier']:g} % gross 2D outliers "
        f"on {stress['n_cameras']} cameras; the rendered run draws the performer from "
        f"{render['render']} cameras and detects it with the bundled pose model.",
        tables=[
            Table(("preset", "self-similarity AUC", "all pairs AUC"),
                  [*aucs(result["mean_auc"]),
                   ("the paper (its own figures)", paper["self_similarity"],
                    paper["all_pairs"])]),
            Table(("stress run preset", "self-similarity AUC", "all pairs AUC"),
                  aucs(stress["mean_auc"])),
            Table(("rendered run preset", "images", "self-similarity AUC", "all pairs AUC"),
                  [(preset, mode, m["self_auc_mean"], m["all_pairs_auc_mean"])
                   for preset, modes in render["modes"].items() for mode, m in modes.items()]),
        ],
        pictures=[(_FIGURES.get(name, name), folder / name) for name in result["files"]
                  if name.endswith(".png")],
        files=[("Table 1", folder / "table1.md"), ("metrics", folder / "metrics.json"),
               ("stress run", Path(stress["report"]) / "table1.md"),
               ("rendered run", Path(render["report"]) / "table1.md")])
