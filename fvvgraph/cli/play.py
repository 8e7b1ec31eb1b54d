"""``fvvgraph play graph.json``: walk the motion graph in a window, or render a preview."""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

from fvvgraph.cli._units import add_units_option
from fvvgraph.errors import GLUnavailableError, InputError

__all__ = ["register"]

_MODES = ("skeleton", "proxy", "mesh")
_TRANSITIONS = ("cut", "blend")
_CAMERAS = ("follow", "orbit")


def _size(text: str) -> tuple[int, int]:
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 1280x720, got {text!r}")
    return int(match.group(1)), int(match.group(2))


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "play", help="play the motion graph interactively, or render a preview offscreen",
        description="Walk a motion graph over skeletons, proxy meshes or (--meshes) the "
                    "reconstructed mesh sequences, streamed from disk; at a blend the meshes "
                    "cross-dissolve. In the window, keys 1-9 request labels (the HUD lists "
                    "them), R toggles the random walk, Space pauses, . steps, +/- change speed, "
                    "C cut/blend, P proxy (mesh, skeleton, proxy with --meshes), O orbit, Esc "
                    "quits.")
    p.add_argument("graph", help="graph.json written by `fvvgraph build`")
    p.add_argument("--offscreen", action="store_true",
                   help="render headless (EGL) to --out instead of opening a window")
    p.add_argument("--frames", type=int, default=300, help="frames to render offscreen (300)")
    p.add_argument("--out", help="offscreen output: preview.mp4 (every frame) or preview.png "
                                 "(the last frame); implies --offscreen")
    p.add_argument("--seed", type=int, default=0, help="seed of the random walk (0)")
    p.add_argument("--to", nargs="+", metavar="LABEL", default=[],
                   help="labels to request in turn (a goal-directed walk)")
    p.add_argument("--no-random", action="store_true",
                   help="while nothing is requested, continue clips instead of walking at random")
    p.add_argument("--start", metavar="NODE", help="node to start at (default: the first)")
    p.add_argument("--mode", choices=_MODES,
                   help="what to draw (skeleton; mesh with --meshes, which it needs)")
    p.add_argument("--meshes", metavar="DIR",
                   help="reconstructed meshes, DIR/<take>/<frame>.ply|obj (docs/meshes.md); "
                        "every planned frame is checked first")
    p.add_argument("--missing-meshes", choices=("error", "skip"), default="error",
                   help="with --meshes: a planned frame without a mesh is an error, or not "
                        "checked (the player stops if it shows one) (error)")
    p.add_argument("--mesh-budget", type=float, default=256.0, metavar="MB",
                   help="with --meshes: megabytes of decoded meshes kept in memory (256)")
    p.add_argument("--transition", choices=_TRANSITIONS, default="cut",
                   help="at a transition: cut (as FVV meshes are sequenced) or blend (cut)")
    p.add_argument("--camera", choices=_CAMERAS, default="follow", help="camera (follow)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (1.0)")
    p.add_argument("--size", type=_size, default=(1280, 720), help="image size WxH (1280x720)")
    p.add_argument("--no-hud", action="store_true", help="leave the text overlay out")
    p.add_argument("--seconds", type=float, help="close the window after this many seconds")
    add_units_option(p, recorded=True)
    p.set_defaults(run=run)


def _load(path: str, units: str | None = None) -> tuple[Any, Any]:
    from fvvgraph.graph.frames import load_clips
    from fvvgraph.graph.io import read_graph

    graph = read_graph(path)
    return graph, load_clips(graph, units=units)


def run(args: argparse.Namespace) -> int:
    from fvvgraph.player.session import make_player

    offscreen = args.offscreen or args.out is not None
    if offscreen and args.out is None:
        raise InputError("--offscreen needs --out preview.mp4 or --out preview.png")
    if args.frames < 1:
        raise InputError(f"--frames must be a positive integer, got {args.frames}")
    if not offscreen:
        from fvvgraph.player.context import display_available
        from fvvgraph.player.window import NO_DISPLAY_HINT

        if not display_available():  # say so before spending time loading the graph
            raise GLUnavailableError(f"no display to open a window on (DISPLAY is not set); "
                                     f"{NO_DISPLAY_HINT.replace('GRAPH', args.graph)}")
    mode = args.mode or ("mesh" if args.meshes else "skeleton")
    if mode == "mesh" and not args.meshes:
        raise InputError("--mode mesh draws the reconstructed meshes: give --meshes DIR")
    if not args.mesh_budget > 0:
        raise InputError(f"--mesh-budget must be a positive number of MB, got {args.mesh_budget}")
    graph, clips = _load(args.graph, args.units)
    options = dict(rng=args.seed, start=args.start, random=not args.no_random,
                   transition=args.transition, goals=args.to, mode=mode, camera=args.camera,
                   speed=args.speed, hud=not args.no_hud, source=args.graph)
    if args.meshes:
        from fvvgraph.cli._progress import progress_callback
        from fvvgraph.graph.meshes import bind_meshes
        from fvvgraph.player.meshes import make_mesh_player

        with progress_callback("checking meshes") as advance:
            bound = bind_meshes(graph, args.meshes, clips, missing=args.missing_meshes,
                                progress=advance)
        player: Any = make_mesh_player(graph, clips, bound,
                                       budget=int(args.mesh_budget * 2**20), **options)
    else:
        player = make_player(graph, clips, **options)
    try:
        return _play(args, player, offscreen)
    finally:
        player.close()


def _play(args: argparse.Namespace, player: Any, offscreen: bool) -> int:
    if offscreen:
        from fvvgraph.cli._progress import progress_callback
        from fvvgraph.player.offscreen import write_preview

        with progress_callback("rendering", total=args.frames) as advance:
            path = write_preview(player, args.out, frames=args.frames, size=args.size,
                                 progress=advance)
        width, height = args.size
        print(f"wrote {path} ({args.frames} frames at {player.fps:g} fps, {width}x{height}, "
              f"{player.mode}, {args.transition})")
        return 0
    from fvvgraph.player.window import run_window

    result = run_window(player, size=args.size, max_seconds=args.seconds)
    print(f"played {result.frames} frames in {result.seconds:.1f} s", file=sys.stderr)
    return 0
