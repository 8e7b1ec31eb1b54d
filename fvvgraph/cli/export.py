"""``fvvgraph export usd|gltf|godot graph.json [--walk walk.json] --out PATH``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fvvgraph.cli._units import add_units_option

__all__ = ["register", "run"]

_DESCRIPTION = """\
usd    a folder: library.usda (graph prims, a 'clip' variant set), rig.usda, one UsdSkel layer
       per clip, baked blend layers, and per --walk a value-clip walk layer + a flattened copy;
       --meshes adds FVV mesh sequences (MESHES/<take>/*.obj|ply, named by take frame)
gltf   a .glb: skeleton, skinned capsule proxy, one animation per clip (+ one per walk),
       the graph in the root node's extras; with --meshes instead the reconstructed meshes,
       a node per graph node whose frames a STEP scale animation shows in turn (no --walk)
godot  a Godot 4 AnimationNodeStateMachine .tres (one state per graph node)
The graph JSON stays the authoritative file. Fields: docs/export.md.
"""


def register(subparsers: Any) -> None:
    from fvvgraph.export.files import EXPORT_KINDS
    from fvvgraph.export.usd_library import BLEND_MODES
    from fvvgraph.export.usd_meshes import MISSING_MODES

    parser = subparsers.add_parser(
        "export", help="USD library / GLB / Godot state machine of a graph",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("kind", choices=EXPORT_KINDS, help="what to write")
    parser.add_argument("graph", type=Path, metavar="GRAPH_JSON", help="graph.json")
    parser.add_argument("--walk", type=Path, action="append", default=[], metavar="WALK_JSON",
                        help="a walk to export as a sequence (repeatable)")
    parser.add_argument("--out", required=True, type=Path, metavar="PATH",
                        help="usd: a folder; gltf: a .glb; godot: a .tres")
    parser.add_argument("--meshes", type=Path, metavar="DIR",
                        help="usd, gltf: reconstructed meshes, DIR/<take>/<frame>.ply|obj "
                             "(docs/meshes.md)")
    parser.add_argument("--missing-meshes", choices=MISSING_MODES, default="error",
                        help="usd, gltf: frames without a mesh are an error or skipped "
                             "(default: %(default)s)")
    parser.add_argument("--no-proxy", action="store_true", help="leave out the capsule mesh")
    parser.add_argument("--display", action="store_true",
                        help="usd: add display joints (Points) and bones (BasisCurves)")
    parser.add_argument("--blends", choices=BLEND_MODES, default="walks",
                        help="usd: bake blend frames for the transitions the walks take, or for "
                             "all transitions (default: %(default)s)")
    parser.add_argument("--library", default="", metavar="NAME",
                        help="godot: AnimationLibrary holding the clips (default: the global one)")
    add_units_option(parser, recorded=True)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.export.files import export_files

    with progress_callback(f"export {args.kind}") as advance:
        written = export_files(
            args.kind, args.graph, args.out, walks=args.walk, meshes=args.meshes,
            missing_meshes=args.missing_meshes, proxy=not args.no_proxy, display=args.display,
            library=args.library, blends=args.blends, units=args.units, progress=advance)
    print(f"wrote {args.out}" + ("" if len(written) <= 1 else
                                 f" ({', '.join(str(p.relative_to(args.out)) for p in written)})"))
    return 0
