"""The evaluation's figures (matplotlib, Agg canvas only; no pyplot state).

* ``fig4_heatmaps.png``: per clip, the normalised temporal ground truth, its binary
  classification (< 0.3) and the detector's static score (t = 0), as the paper's Figure 4;
* ``fig5_window_sweep.png``: the sweep clip's self-similarity filtered with t = 0..4, normalised,
  and thresholded at 0.4 (the paper's Figure 5), with each window's AUC;
* ``fig6_roc.png``: self-similarity ROC curves of every clip, one panel per preset (Figure 6);
* ``auc_vs_noise.png``: mean AUCs against the 2D noise level;
* ``errors2d_real_vs_simulated.png``: with the bundled 2D error model, the error sizes of the
  real Pose2Sim detections and of the model's simulation of the same capture, per view, and
  their correlations over time and along bones;
* ``rendered_keypoints.png`` (with ``render``): rendered frames from a front, a side and a back
  camera with the keypoints the pose model found on them.

Heatmaps are in frames (row = frame of the first clip), dark = similar, with colour bars.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.evaluation.published import PAPER_AUC
from fvvgraph.evaluation.run import Evaluation
from fvvgraph.plots import new_figure, save_figure

__all__ = ["snapshot_figure", "write_figures"]


def _figure(width: float, height: float) -> Any:
    return new_figure(width, height, layout="constrained")


def _heat(
    ax: Any,
    fig: Any,
    matrix: np.ndarray,
    title: str,
    label: str,
    cmap: str = "viridis",
    vmin: float | None = 0.0,
    vmax: float | None = None,
) -> None:
    image = ax.imshow(
        matrix, cmap=cmap, vmin=vmin, vmax=vmax, origin="upper", interpolation="nearest"
    )
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("frame", fontsize=8)
    ax.set_ylabel("frame", fontsize=8)
    ax.tick_params(labelsize=7)
    bar = fig.colorbar(image, ax=ax, shrink=0.8)
    bar.set_label(label, fontsize=7)
    bar.ax.tick_params(labelsize=6)


def _fig4(ev: Evaluation, folder: Path) -> Path:
    from fvvgraph.evaluation.groundtruth import SIMILAR_BELOW, binary_classification

    preset = next(iter(ev.static))
    n = len(ev.clips)
    fig = _figure(3.0 * n, 8.2)
    axes = fig.subplots(3, n, squeeze=False)
    for k, name in enumerate(ev.clips):
        gt = ev.ground_truth[(k, k)]
        static = ev.static[preset][(k, k)]
        top = np.nanmax(static)
        _heat(axes[0, k], fig, gt, f"{name}\nground truth (normalised)", "GT", "magma", 0, 1)
        _heat(
            axes[1, k],
            fig,
            binary_classification(gt).astype(float),
            f"{name}\nGT < {SIMILAR_BELOW} (1 = similar)",
            "similar",
            "gray_r",
            0,
            1,
        )
        _heat(
            axes[2, k],
            fig,
            static / top if top > 0 else static,
            f"{name}\n{preset}: static score t=0",
            "score / max",
            "magma",
            0,
            1,
        )
    fig.suptitle(
        "Self-similarity: temporal ground truth, binary classification, detector (dark = similar)",
        fontsize=11,
    )
    return save_figure(fig, folder / "fig4_heatmaps.png")


def _fig5(ev: Evaluation, folder: Path) -> Path:
    preset = next(iter(ev.static))
    sweep = ev.config.sweep_clip if ev.config.sweep_clip in ev.clips else ev.clips[0]
    k = ev.clips.index(sweep)
    from fvvgraph.detector.matching.temporal import temporal_filter

    static = ev.static[preset][(k, k)]
    rows = {r["window"]: r for r in ev.window_sweep[preset]}
    windows = list(rows)
    fig = _figure(2.9 * len(windows), 5.8)
    axes = fig.subplots(2, len(windows), squeeze=False)
    for c, t in enumerate(windows):
        filtered = temporal_filter(static, t)
        top = np.nanmax(filtered)
        norm = filtered / top if top > 0 else filtered
        auc = rows[t]["sweep_clip_auc"]
        auc_text = "–" if auc is None else f"{auc:.3f}"
        _heat(axes[0, c], fig, norm, f"t = {t} (AUC {auc_text})", "score / max", "magma", 0, 1)
        _heat(
            axes[1, c],
            fig,
            (norm < 0.4).astype(float),
            f"t = {t}: score < 0.4\n{rows[t]['false_matches_at_n']} false of "
            f"{rows[t]['similar_cells']} lowest",
            "below 0.4",
            "gray_r",
            0,
            1,
        )
    fig.suptitle(f"Temporal window sweep, {sweep} self-similarity ({preset} preset)", fontsize=11)
    return save_figure(fig, folder / "fig5_window_sweep.png")


def _fig6(ev: Evaluation, folder: Path) -> Path:
    from fvvgraph.detector.presets import get_preset
    from fvvgraph.evaluation.groundtruth import binary_classification
    from fvvgraph.evaluation.roc import pair_cells, roc_curve

    presets = list(ev.scores)
    fig = _figure(4.6 * len(presets), 4.4)
    axes = fig.subplots(1, len(presets), squeeze=False)[0]
    for ax, preset in zip(axes, presets, strict=True):
        for k, name in enumerate(ev.clips):
            gt = ev.ground_truth[(k, k)]
            cells = pair_cells(gt.shape[0], gt.shape[1], True)
            curve = roc_curve(ev.scores[preset][(k, k)][cells], binary_classification(gt)[cells])
            auc = ev.auc[preset][(k, k)]
            if curve is None or auc is None:
                continue
            ax.plot(curve[0], curve[1], label=f"{name} (AUC {auc:.3f})", linewidth=1.2)
        ax.plot([0, 1], [0, 1], color="0.6", linestyle=":", linewidth=0.8, label="chance")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.01)
        ax.set_xlabel("false positive rate")
        ax.set_ylabel("true positive rate")
        ax.set_title(f"Self-similarity ROC, preset {preset} (t = {get_preset(preset).window})")
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)
    return save_figure(fig, folder / "fig6_roc.png")


def _noise(ev: Evaluation, folder: Path) -> Path:
    fig = _figure(6.0, 4.2)
    ax = fig.subplots()
    for preset, rows in ev.noise_sweep.items():
        x = [r["noise_px"] for r in rows]
        for key, style in (("self_auc_mean", "-o"), ("all_pairs_auc_mean", "--s")):
            y = [np.nan if r[key] is None else r[key] for r in rows]
            ax.plot(x, y, style, label=f"{preset}: {key.replace('_', ' ')}", markersize=4)
    ax.axvline(
        ev.config.noise_px,
        color="0.5",
        linestyle=":",
        linewidth=1,
        label=f"evaluated level ({ev.config.noise_px:g} px)",
    )
    paper_self, paper_all = PAPER_AUC["self_auc_mean"], PAPER_AUC["all_pairs_auc_mean"]
    ax.axhline(paper_self, color="tab:red", linewidth=0.8, alpha=0.6,
               label=f"paper self {paper_self:g}")
    ax.axhline(paper_all, color="tab:purple", linewidth=0.8, alpha=0.6,
               label=f"paper all {paper_all:g}")
    ax.set_xlabel("2D noise sigma at the reference apparent height (px)")
    ax.set_ylabel("mean AUC")
    ax.set_title("AUC against 2D detection noise")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save_figure(fig, folder / "auc_vs_noise.png")


def _window_auc(ev: Evaluation, folder: Path) -> Path:
    fig = _figure(6.0, 4.0)
    ax = fig.subplots()
    for preset, rows in ev.window_sweep.items():
        x = [r["window"] for r in rows]
        for key, style in (
            ("self_auc_mean", "-o"),
            ("all_pairs_auc_mean", "--s"),
            ("sweep_clip_auc", ":^"),
        ):
            y = [np.nan if r[key] is None else r[key] for r in rows]
            ax.plot(x, y, style, label=f"{preset}: {key.replace('_', ' ')}", markersize=4)
    ax.set_xlabel("temporal window t (frames)")
    ax.set_ylabel("AUC")
    ax.set_xticks(sorted({r["window"] for rows in ev.window_sweep.values() for r in rows}))
    ax.set_title("AUC against the temporal window")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save_figure(fig, folder / "auc_vs_window.png")


def _errors2d(check: dict[str, Any], folder: Path) -> Path:
    views = check["views"]
    fig = _figure(4.0 * (len(views) + 1), 3.6)
    axes = fig.subplots(1, len(views) + 1, squeeze=False)[0]
    for ax, (view, d) in zip(axes, views.items(), strict=False):
        edges = 100 * np.asarray(d["histogram_edges"])
        for key, colour in (("real", "tab:blue"), ("simulated", "tab:orange")):
            counts = np.asarray(d[f"{key}_counts"], dtype=float)
            ax.stairs(counts / max(counts.sum(), 1), edges, color=colour,
                      label=f"{key} (median {100 * d[key][2]:.2f} %)")
        ax.set_xlabel("2D error, % of the performer's apparent height")
        ax.set_ylabel("share of observations")
        ax.set_title(f"{view} views", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    ax = axes[-1]
    names = ["over time (1 frame)", "along a bone"]
    real = [check["rho_time"]["real"], check["rho_bone"]["real"]]
    sim = [check["rho_time"]["simulated"], check["rho_bone"]["simulated"]]
    x = np.arange(2)
    ax.bar(x - 0.18, real, 0.36, label="real", color="tab:blue")
    ax.bar(x + 0.18, sim, 0.36, label="simulated", color="tab:orange")
    ax.set_xticks(x, names, fontsize=8)
    ax.set_ylabel("correlation of errors")
    ax.set_ylim(0, 1)
    ax.set_title(f"{check['source']}: real OpenPose against the model", fontsize=9)
    ax.legend(fontsize=7)
    return save_figure(fig, folder / "errors2d_real_vs_simulated.png")


def snapshot_figure(snapshots: list[Any], path: Path, title: str = "") -> Path:
    """The rendered frames (front, side, back) with the keypoints the pose model found drawn
    on them: BODY_25's bones, the performer's left in blue, right in orange, the middle in
    white; each panel cropped around the performer."""
    from fvvgraph.skeleton import BODY_25

    fig = _figure(3.2 * max(len(snapshots), 1), 5.0)
    axes = fig.subplots(1, max(len(snapshots), 1), squeeze=False)[0]
    side = ["left" if n.startswith("L") else "right" if n.startswith("R") else "mid"
            for n in BODY_25.joints]
    colour = {"left": "#1f77ff", "right": "#ff7f0e", "mid": "white"}
    for ax, snap in zip(axes, snapshots, strict=False):
        image, pts = snap.image, snap.points
        ok = np.isfinite(pts).all(axis=1) & (snap.confidence > 0)
        # the crop: the performer's silhouette against the backdrop, with a margin
        fg = np.abs(image.astype(np.int16) - image[0, 0].astype(np.int16)).sum(axis=2) > 24
        rows, cols = np.nonzero(fg)
        if rows.size:
            top, bottom = rows.min(), rows.max()
            centre = 0.5 * (cols.min() + cols.max())
            half = 0.5 * max(bottom - top, cols.max() - cols.min()) * 1.15 + 8
            mid = 0.5 * (top + bottom)
            ax.set_xlim(centre - half * 0.62, centre + half * 0.62)
            ax.set_ylim(mid + half, mid - half)
        ax.imshow(image, interpolation="bilinear")
        for j, parent in enumerate(BODY_25.parents):
            if parent >= 0 and ok[j] and ok[parent]:
                ax.plot(pts[[j, parent], 0], pts[[j, parent], 1], "-", lw=1.6,
                        color=colour[side[j]])
        ax.scatter(pts[ok, 0], pts[ok, 1], s=9, c=[colour[side[j]] for j in np.flatnonzero(ok)],
                   edgecolors="black", linewidths=0.4, zorder=3)
        ax.set_title(f"{snap.view}: {snap.camera}, {snap.clip} frame {snap.frame}\n"
                     f"{int(ok.sum())} of {len(ok)} joints found", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path)


def write_figures(ev: Evaluation, folder: Path) -> list[Path]:
    """Write every figure of the report into ``folder`` and return their paths."""
    written = [
        _fig4(ev, folder),
        _fig5(ev, folder),
        _fig6(ev, folder),
        _noise(ev, folder),
        _window_auc(ev, folder),
    ]
    if "error_model" in ev.studio:
        written.append(_errors2d(ev.studio["error_model"], folder))
    if ev.snapshots:
        written.append(snapshot_figure(
            ev.snapshots, folder / "rendered_keypoints.png",
            f"rendered performer, keypoints found by the pose model "
            f"({ev.render.get('pose_model', 'default')})"))
    return written
