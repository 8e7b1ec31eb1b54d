"""The camera sweep's files: ``camera_sweep.json``, ``camera_sweep.md`` and ``camera_sweep.png``.

The JSON holds what the seed decides (every row, the stability summary); the markdown adds the
2D cost per captured frame at the pose model's speed measured in this run (so two runs' tables
differ in that column only).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text, write_json
from fvvgraph.plots import new_figure, save_figure

__all__ = ["sweep_markdown", "write_sweep"]


def _cell(value: float | None, digits: int = 3) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _share(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.1f} %"


def sweep_markdown(sweep: dict[str, Any], seconds_per_image: float | None) -> str:
    """The sweep's table and its reading: from how many cameras the rendered AUC stays within
    0.01 of the largest rig's."""
    per_gpu = sweep["openpose_images_per_gpu_second"]
    lines = ["# How many cameras: joint error, swaps and AUC against camera count and spread", "",
             f"Clips {', '.join(sweep['clips'])}; rendered once from "
             f"{len(sweep['rendered_cameras'])} cameras, every subset a selection of them. "
             "'even': spread around the whole rig; 'one side': over the half facing one side.",
             ""]
    for key, s in sweep["stable"].items():
        spread, preset = key.split("|")
        lines.append(f"- **{preset}, {spread}**: the rendered self AUC stays within 0.01 of "
                     f"the {s['largest']}-camera one from **{s['self_auc_within_0.01_from']}** "
                     f"cameras, the all-pairs AUC from "
                     f"**{s['all_pairs_auc_within_0.01_from']}**.")
    cost_head = ("| 2D s / captured frame here " if seconds_per_image is not None else "")
    lines += ["", "| spread | cameras | preset | mode | self AUC | all-pairs AUC | median joint "
              "error (mm) | joints missing | L/R swapped | OpenPose GPU-s / captured frame "
              f"{cost_head}|",
              "|---|---|---|---|---|---|---|---|---|---|" + ("---|" if cost_head else "")]
    for r in sweep["rows"]:
        cost = f"| {r['cameras'] * seconds_per_image:.2f} " if seconds_per_image is not None \
            and r["mode"] == "rendered" else ("| " if cost_head else "")
        lines.append(
            f"| {r['spread']} | {r['cameras']} | {r['preset']} | {r['mode']} | "
            f"{_cell(r['self_auc_mean'])} | {_cell(r['all_pairs_auc_mean'])} | "
            f"{_cell(r['median_joint_error_mm'], 1)} | {_share(r['missing_joint_fraction'])} | "
            f"{_share(r['left_right_swapped_fraction'])} | {r['cameras'] / per_gpu:.2f} {cost}|")
    lines += ["", f"OpenPose GPU-s: the cameras over the paper's {per_gpu:g} images a second per "
              "GPU. "
              + (f"2D s here: the cameras times the pose model's {seconds_per_image:.3f} s per "
                 "camera image measured in this run (rendering excluded; one process on this "
                 "machine, which others may share)."
                 if seconds_per_image is not None else ""), ""]
    return "\n".join(lines)


def _figure(sweep: dict[str, Any], path: Path) -> Path:
    fig = new_figure(11.0, 3.6, layout="constrained")
    axes = fig.subplots(1, 3)
    keys = [("self_auc_mean", "self-similarity AUC"), ("median_joint_error_mm",
                                                        "median joint error (mm)"),
            ("left_right_swapped_fraction", "left/right pairs swapped")]
    styles = {"rendered": "-", "simulated": "--"}
    markers = {"even": "o", "one side": "s"}
    presets = sorted({r["preset"] for r in sweep["rows"]})
    colours = dict(zip(presets, ("tab:blue", "tab:orange", "tab:green", "tab:red"),
                       strict=False))
    for ax, (key, label) in zip(axes, keys, strict=True):
        for preset in presets:
            for mode, style in styles.items():
                for spread, marker in markers.items():
                    rows = sorted((r for r in sweep["rows"] if r["preset"] == preset
                                   and r["mode"] == mode and r["spread"] == spread
                                   and r[key] is not None), key=lambda r: r["cameras"])
                    if rows:
                        ax.plot([r["cameras"] for r in rows], [r[key] for r in rows],
                                style, marker=marker, ms=4, color=colours[preset],
                                label=f"{preset} {mode} {spread}")
        ax.set_xscale("log")
        ax.set_xticks(sweep["counts"])
        ax.set_xticklabels([str(c) for c in sweep["counts"]])
        ax.set_xlabel("cameras")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:  # a tiny run may have no defined AUC
            ax.legend(fontsize=6)
            break
    fig.suptitle("camera count and spread: rendered (solid) and simulated (dashed) detections",
                 fontsize=9)
    return save_figure(fig, path)


def write_sweep(sweep: dict[str, Any], seconds_per_image: float | None,
                folder: Path) -> list[Path]:
    """Write the sweep's JSON, markdown table and figure into ``folder``."""
    return [write_json(folder / "camera_sweep.json",
                       {"format": "fvvgraph.camera_sweep", "version": 1, **sweep}),
            atomic_write_text(folder / "camera_sweep.md",
                              sweep_markdown(sweep, seconds_per_image)),
            _figure(sweep, folder / "camera_sweep.png")]
