"""``fvvgraph evaluate --out report/``: the virtual-studio benchmark of the paper (ROC/AUC)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["register", "run"]

_DESCRIPTION = """\
Judge the detector by the paper's own measure (MacQuarrie & Steed 2020, Section 5.1): real mocap
clips of the paper's six motions (walk forward, start, stop, jump, turn 180, walk arc) drive a
skinned proxy avatar (1.72 m) inside a virtual ring of calibrated 2048x2048 cameras; simulated
OpenPose detections (2D errors with the structure measured on real OpenPose keypoints of the
Pose2Sim trial: per joint and view bias and spread, correlated over time and along bones, left/
right confusions; confidences, occlusion from the avatar, dropouts, outliers) are written as a
capture folder and read back; each preset triangulates and scores them, and ROC/AUC (with 95 %
bootstrap intervals over seeds and frames) are computed against the mesh ground truth (0.5
vertex position + 0.5 vertex velocity difference, normalised over all the motions as the paper
does, similar below 0.3).

Writes OUT/metrics.json (every parameter, the seed, mean self-similarity and all-pairs AUC per
preset), OUT/table1.md and .html, and figures: fig4_heatmaps.png, fig5_window_sweep.png,
fig6_roc.png, auc_vs_noise.png, auc_vs_window.png; with --render rendered_keypoints.png (a
front, a side and a back camera's frame with the keypoints found), with --cameras-sweep
camera_sweep.md, .json and .png. The same seed gives the same metrics.json.

--noise is the 2D noise sigma (px) at the rig's reference apparent height; the default was
measured on the Pose2Sim balancing trial (real OpenPose; see fvvgraph.studio.noise), 'pose2sim'
measures it again from the fetched trial.
"""


def register(subparsers: Any) -> None:
    from fvvgraph.detector.presets import PRESETS
    from fvvgraph.evaluation.config import RENDER_CAMERAS, SWEEP_CAMERAS
    from fvvgraph.studio.detections import DetectionNoise
    from fvvgraph.studio.noise import PAPER_NOISE_PX
    from fvvgraph.studio.secondary import SECONDARY_KINDS

    OUTLIER_RATE = DetectionNoise.outlier
    OUTLIER_CONFIDENCE = DetectionNoise.outlier_confidence

    parser = subparsers.add_parser(
        "evaluate",
        help="virtual-studio benchmark: ROC/AUC against a mesh ground truth, heatmaps",
        description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--out", required=True, type=Path, metavar="DIR", help="report folder (created)"
    )
    parser.add_argument(
        "--preset",
        action="append",
        choices=sorted(PRESETS),
        default=None,
        help="preset to evaluate (repeatable; default: paper and default)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the detections (default 0)")
    parser.add_argument(
        "--cameras",
        type=int,
        default=50,
        metavar="N",
        help="cameras of the cylinder rig (default 50, the paper's ~50)",
    )
    parser.add_argument(
        "--rig",
        type=Path,
        default=None,
        metavar="CALIBRATION",
        help="use a real calibration file as the rig instead of the cylinder",
    )
    parser.add_argument(
        "--noise",
        default=str(PAPER_NOISE_PX),
        metavar="PX|pose2sim",
        help=f"2D noise sigma in px at the reference size (default "
        f"{PAPER_NOISE_PX}, measured on the Pose2Sim trial)",
    )
    parser.add_argument(
        "--noise-levels",
        type=float,
        nargs="+",
        default=None,
        metavar="PX",
        help="levels of the AUC-vs-noise sweep (default 0, 1/2, 1, 2, 4 x noise)",
    )
    parser.add_argument(
        "--length-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="clip lengths = the paper's x F (default 1; smaller is faster)",
    )
    parser.add_argument(
        "--normalisation",
        choices=("pair", "global"),
        default="global",
        help="ground-truth normalisation: all pairs by one maximum (default, the paper's) or "
        "each pair by its own",
    )
    parser.add_argument(
        "--errors",
        default="bundled",
        metavar="MODEL|independent",
        help="2D error model: 'bundled' (measured on real detections, default), a model file "
        "(python -m fvvgraph.cli.fit_error_model) or 'independent' Gaussian noise",
    )
    parser.add_argument(
        "--outliers",
        type=float,
        default=None,
        metavar="RATE",
        help="rate of gross 2D outliers (a joint anywhere in the performer's box, with a "
        f"confidence of {OUTLIER_CONFIDENCE[0]:g}-{OUTLIER_CONFIDENCE[1]:g}) on top of the "
        f"error model (default {OUTLIER_RATE:g}; 0.2 is the stress test of robust "
        "triangulation)",
    )
    parser.add_argument(
        "--secondary",
        default=None,
        metavar="|".join(SECONDARY_KINDS),
        help="secondary motion on the avatar: 'skirt' hangs a spring-lagged skirt from the hips "
        "that moves the ground-truth mesh but not the skeleton (the paper's future work); "
        "default none",
    )
    parser.add_argument(
        "--render",
        type=int,
        nargs="?",
        const=RENDER_CAMERAS,
        default=0,
        metavar="N",
        help="also render the performer (the MakeHuman body, dressed, driven by the clips' "
        f"skeletons) from N of the cameras (default {RENDER_CAMERAS}, evenly spread), run the "
        "pose model on the images (the paper's pipeline) for walk forward, start and stop, "
        "compare its AUCs with simulated detections of the same cameras, and draw a front, a "
        "side and a back frame with its keypoints (minutes; default off)",
    )
    parser.add_argument(
        "--render-model",
        default=None,
        metavar="MODEL",
        help="pose model run on the rendered images: a bundled model's name or an ONNX file "
        "(default the package's default model, as `fvvgraph pose2d`)",
    )
    parser.add_argument(
        "--cameras-sweep",
        type=int,
        nargs="*",
        default=None,
        metavar="N",
        help="how many cameras a studio needs: render and detect once from the largest count, "
        "then joint error, swaps and AUCs of rendered and simulated detections for each count "
        f"(default {' '.join(map(str, SWEEP_CAMERAS))}) spread evenly and on one side, and the "
        "2D cost per captured frame: OUT/camera_sweep.{md,json,png} (tens of minutes)",
    )
    parser.add_argument(
        "--keep-capture",
        action="store_true",
        help="keep the simulated capture folder as OUT/capture",
    )
    parser.set_defaults(run=run)


def _noise(value: str) -> tuple[float, dict[str, Any] | None]:
    from fvvgraph.errors import InputError

    if value.strip().lower() == "pose2sim":
        from fvvgraph.samples import pose2sim_demo
        from fvvgraph.studio.detections import reference_height_px
        from fvvgraph.studio.noise import measure_capture_noise
        from fvvgraph.studio.rig import cylinder_rig

        measured = measure_capture_noise(pose2sim_demo())
        sigma = measured["sigma_relative"] * reference_height_px(cylinder_rig(50))
        return round(float(sigma), 3), measured
    try:
        sigma = float(value)
    except ValueError:
        raise InputError(
            f"--noise: expected a number of pixels or 'pose2sim', got {value!r}"
        ) from None
    return sigma, None


def run(args: argparse.Namespace) -> int:
    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.errors import InputError
    from fvvgraph.evaluation.config import SWEEP_CAMERAS, EvaluationConfig
    from fvvgraph.evaluation.measures import mean_auc
    from fvvgraph.evaluation.published import PAPER_AUC
    from fvvgraph.evaluation.report import write_report
    from fvvgraph.evaluation.run import evaluate

    if args.cameras < 2:
        raise InputError(f"--cameras: expected an integer >= 2, got {args.cameras}")
    from fvvgraph.studio.secondary import SECONDARY_KINDS

    if args.secondary is not None and args.secondary not in SECONDARY_KINDS:
        raise InputError(f"--secondary: expected one of {', '.join(SECONDARY_KINDS)}, got "
                         f"{args.secondary!r}")
    if args.outliers is not None and not 0.0 <= args.outliers <= 1.0:
        raise InputError(f"--outliers: expected a rate in [0, 1], got {args.outliers}")
    noise, measured = _noise(args.noise)
    config = EvaluationConfig(
        presets=tuple(args.preset or ("paper", "default")),
        seed=args.seed,
        n_cameras=args.cameras,
        rig=str(args.rig) if args.rig else None,
        noise_px=noise,
        noise_levels=tuple(args.noise_levels) if args.noise_levels else None,
        length_scale=args.length_scale,
        normalisation=args.normalisation,
        detection={"error_model": None if args.errors == "independent" else args.errors,
                   **({"outlier": args.outliers} if args.outliers is not None else {})},
        render=args.render,
        render_model=args.render_model,
        camera_sweep=tuple(args.cameras_sweep or SWEEP_CAMERAS)
        if args.cameras_sweep is not None else (),
        secondary=args.secondary,
    )
    if measured is not None:
        print(
            f"noise measured on the Pose2Sim trial: sigma {measured['sigma_px']:.2f} px on a "
            f"{measured['apparent_height_px']:.0f} px performer -> {noise:.2f} px here",
            file=sys.stderr,
        )
    out = Path(args.out)
    capture = out / "capture" if args.keep_capture else None
    started = time.perf_counter()
    with progress_callback("evaluate") as advance:
        ev = evaluate(config, capture_dir=capture, progress=lambda stage, n: advance(n))
        written = write_report(ev, out)
    elapsed = time.perf_counter() - started
    for name, aucs in ev.auc.items():
        self_mean = mean_auc(aucs, self_only=True)
        all_mean = mean_auc(aucs, self_only=False)
        print(
            f"{name:8s} self-similarity AUC {_fmt(self_mean)} (paper "
            f"{PAPER_AUC['self_auc_mean']}), all pairs {_fmt(all_mean)} (paper "
            f"{PAPER_AUC['all_pairs_auc_mean']})"
        )
    cams = ev.studio["rig"]["cameras"]
    print(
        f"{len(ev.clips)} clips ({', '.join(ev.clips)}), {cams} cameras, noise {noise:g} px, "
        f"seed {config.seed}; {elapsed:.0f} s"
    )
    if ev.render:
        for preset, modes in ev.render["presets"].items():
            r, s = modes["rendered"], modes["simulated"]
            print(f"{preset:8s} rendered on {len(ev.render['cameras'])} cameras: self AUC "
                  f"{_fmt(r['self_auc_mean'])} (simulated {_fmt(s['self_auc_mean'])}), all "
                  f"pairs {_fmt(r['all_pairs_auc_mean'])} (simulated "
                  f"{_fmt(s['all_pairs_auc_mean'])}), median joint error "
                  f"{r['median_joint_error_mm']} mm, missing "
                  f"{100 * r['missing_joint_fraction']:.1f} %, swapped "
                  f"{100 * (r['left_right_swapped_fraction'] or 0):.1f} %")
    for key, st in (ev.camera_sweep or {}).get("stable", {}).items():
        spread, preset = key.split("|")
        print(f"{preset:8s} {spread}: rendered self AUC within 0.01 of {st['largest']} cameras' "
              f"from {st['self_auc_within_0.01_from']} cameras")
    print(f"wrote {len(written)} files to {out}")
    return 0


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"
