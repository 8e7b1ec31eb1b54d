"""The house's layering, written once: imports only flow down the pipeline, and no module cycles.

:data:`LAYERS` lists the layers from the bottom up; each layer holds one or more *rooms* (module
prefixes). A module may import its own room, any room of a lower layer, and the packages that
contain it (their ``__init__``). Rooms of one layer are siblings and never import each other
(the player does not import an export, nor an export the player). Every import counts:
module-level and inside functions, ``importlib.import_module`` with a literal name, and the
lazy tables (``_LAZY``) of package ``__init__`` files, whose entries may also point anywhere
inside their own package. ``from package import name`` counts as an import of the module that
the package's lazy table says defines ``name``.
"""

from __future__ import annotations

import ast
import shutil
from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "fvvgraph"

#: From the bottom of the house up. Each inner tuple is a room (module prefixes; ``"fvvgraph"``
#: alone is the root package's ``__init__``, not everything below it).
LAYERS: tuple[tuple[tuple[str, ...], ...], ...] = (
    (("fvvgraph", "fvvgraph._lazy", "fvvgraph.errors", "fvvgraph.conventions", "fvvgraph._io",
      "fvvgraph._compiled",
      "fvvgraph._dask", "fvvgraph.canonical_math", "fvvgraph.plots"),),
    (("fvvgraph.skeleton", "fvvgraph.clip", "fvvgraph.labels", "fvvgraph.cameras",
      "fvvgraph.proxy_body"),),
    (("fvvgraph.io", "fvvgraph.samples"),),
    (("fvvgraph.detector", "fvvgraph.detector.presets", "fvvgraph.detector.segment"),),
    (("fvvgraph.detector.pose2d",),),
    (("fvvgraph.detector.triangulation",),),
    (("fvvgraph.detector.matching",),),
    # the engine's data (per-frame features, the screen's layout) below its kernels and passes
    (("fvvgraph.detector.matching.engine.features",
      "fvvgraph.detector.matching.engine.screen_layout"),),
    (("fvvgraph.detector.matching.engine",),),
    (("fvvgraph.graph",),),
    (("fvvgraph.player",), ("fvvgraph.export",)),
    (("fvvgraph.studio",),),
    (("fvvgraph.evaluation",),),
    (("fvvgraph.demo",),),
    (("fvvgraph.cli", "fvvgraph.__main__"),),
)


@dataclass(frozen=True)
class Import:
    """One import found in ``source`` (line ``line``) of ``target``; ``lazy`` for a lazy table."""

    source: str
    target: str
    line: int
    lazy: bool = False


def _modules(root: Path) -> dict[str, Path]:
    out = {}
    for path in root.rglob("*.py"):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _lazy_table(tree: ast.Module) -> dict[str, str]:
    table: dict[str, str] = {}
    for node in tree.body:
        target = (node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1
                  else node.target if isinstance(node, ast.AnnAssign) else None)
        if (isinstance(target, ast.Name) and target.id == "_LAZY" and node.value is not None
                and isinstance(node.value, ast.Dict)):
            table = {k.value: v.value for k, v in zip(node.value.keys, node.value.values,
                                                       strict=True)
                     if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)}
    return table


class House:
    """The modules of a package tree and every import between them."""

    def __init__(self, root: Path) -> None:
        self.paths = _modules(root)
        self.trees = {m: ast.parse(p.read_text(), str(p)) for m, p in self.paths.items()}
        self.lazy = {}
        for module, tree in self.trees.items():
            table = _lazy_table(tree)
            self.lazy[module] = {name: target if target.startswith("fvvgraph") else
                                 f"{module}.{target}" for name, target in table.items()}
        self.imports = [imp for module in self.paths for imp in self._imports_of(module)]

    def _existing(self, name: str) -> str:
        while name not in self.paths and "." in name:
            name = name.rsplit(".", 1)[0]
        return name

    def _resolve(self, base: str, names: list[str]) -> list[str]:
        if base in self.paths and base in self.lazy:
            out = [self.lazy[base][n] for n in names if n in self.lazy[base]]
            out += [f"{base}.{n}" for n in names if f"{base}.{n}" in self.paths]
            if len(out) < len(names):
                out.append(base)
            return out
        subs = [f"{base}.{n}" for n in names if f"{base}.{n}" in self.paths]
        return subs if len(subs) == len(names) else [*subs, base]

    def _imports_of(self, module: str) -> list[Import]:
        is_package = self.paths[module].name == "__init__.py"
        found: list[Import] = []
        for node in ast.walk(self.trees[module]):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = module.split(".")
                    parts = parts if is_package else parts[:-1]
                    parts = parts[: len(parts) - (node.level - 1)]
                    base = ".".join(parts + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                if base.startswith("fvvgraph"):
                    targets = self._resolve(base, [a.name for a in node.names])
            elif (isinstance(node, ast.Call) and node.args
                  and isinstance(node.args[0], ast.Constant)
                  and isinstance(node.args[0].value, str)
                  and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"):
                targets = [node.args[0].value]
            for target in targets:
                if target.startswith("fvvgraph"):
                    resolved = self._existing(target)
                    if resolved != module:
                        found.append(Import(module, resolved, node.lineno))
        for target in self.lazy.get(module, {}).values():
            found.append(Import(module, self._existing(target), 1, lazy=True))
        return found


def room_of(module: str) -> tuple[int, int]:
    """``(layer, room)`` of ``module``: its longest matching prefix in :data:`LAYERS`."""
    best: tuple[int, int, int] | None = None
    for layer, rooms in enumerate(LAYERS):
        for room, prefixes in enumerate(rooms):
            for prefix in prefixes:
                # the root package is a room of its own, not a prefix of every module
                inside = module == prefix or (prefix != "fvvgraph"
                                              and module.startswith(prefix + "."))
                if inside and (best is None or len(prefix) > best[2]):
                    best = (layer, room, len(prefix))
    if best is None:
        raise AssertionError(f"{module} is in no layer: add it to LAYERS in {__file__}")
    return best[0], best[1]


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def violations(house: House) -> list[str]:
    """Every import that runs up the layers or across sibling rooms, and every import cycle."""
    out = []
    graph = nx.DiGraph()
    for imp in house.imports:
        if _within(imp.source, imp.target):
            continue  # a module may use the packages that contain it
        if imp.lazy and _within(imp.target, imp.source):
            continue  # a package's lazy table exports its own modules
        src, dst = room_of(imp.source), room_of(imp.target)
        where = f"{house.paths[imp.source]}:{imp.line}"
        if dst[0] > src[0]:
            out.append(f"{where}: {imp.source} imports {imp.target}, a later layer")
        elif dst[0] == src[0] and dst[1] != src[1]:
            out.append(f"{where}: {imp.source} imports {imp.target}, a sibling room")
        if not imp.lazy:
            graph.add_edge(imp.source, imp.target)
    for cycle in nx.strongly_connected_components(graph):
        if len(cycle) > 1:
            out.append(f"import cycle: {' <-> '.join(sorted(cycle))}")
    return out


def test_every_module_has_a_layer() -> None:
    for module in _modules(PACKAGE):
        room_of(module)


def test_imports_flow_down_and_never_cycle() -> None:
    assert violations(House(PACKAGE)) == []


# Each of these put back one of the imports the house was reshaped to remove (or the import a
# newcomer is most likely to add), in a copy of the package: the checker must name it.
MUTATIONS = {
    "a stage imports the studio it is driven by": (
        "detector/matching/temporal.py", "from fvvgraph.studio.scene import detect\n",
        "temporal imports fvvgraph.studio.scene, a later layer"),
    "the evaluation is imported below the studio": (
        "studio/noise.py", "def _f():\n    from fvvgraph.evaluation.run import evaluate\n",
        "noise imports fvvgraph.evaluation.run, a later layer"),
    "triangulation methods import each other through a string": (
        "detector/triangulation/result.py",
        "import importlib\n"
        "_m = importlib.import_module('fvvgraph.detector.triangulation.robust')\n",
        "import cycle"),
    "the report and its figures import each other": (
        "evaluation/figures.py",
        "def _f():\n    from fvvgraph.evaluation.report import write_report\n",
        "import cycle"),
    "the pose2d adapters and a model module import each other": (
        "detector/pose2d/blazepose.py",
        "def _f():\n    from fvvgraph.detector.pose2d.choose import make_adapter\n",
        "import cycle"),
    "the triangulation imports the matching, a later stage": (
        "detector/triangulation/smoothing.py",
        "from fvvgraph.detector.matching.temporal import temporal_filter\n",
        "smoothing imports fvvgraph.detector.matching.temporal, a later layer"),
    "the player imports an export": (
        "player/geometry.py", "from fvvgraph.export.rig import make_rig\n",
        "geometry imports fvvgraph.export.rig, a sibling room"),
    "the camera model imports a file reader": (
        "cameras.py", "from fvvgraph.io.calibration import read_calibration\n",
        "cameras imports fvvgraph.io.calibration, a later layer"),
    "the engine's data imports its kernels": (
        "detector/matching/engine/features.py",
        "def _f():\n    from fvvgraph.detector.matching.engine.screen import screen_kernels\n",
        "features imports fvvgraph.detector.matching.engine.screen, a later layer"),
    "a lazy table exports a name from a later layer": (
        "io/__init__.py", "_LAZY = {'walk': 'fvvgraph.graph.walk'}\n",
        "fvvgraph.io imports fvvgraph.graph.walk, a later layer"),
}


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("house") / "fvvgraph"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "*.onnx"))
    return root


@pytest.mark.parametrize("case", sorted(MUTATIONS))
def test_the_checker_names_a_bad_import(case: str, package_copy: Path) -> None:
    relative, code, expected = MUTATIONS[case]
    path = package_copy / relative
    original = path.read_text()
    try:
        path.write_text(original + "\n" + code)
        found = violations(House(package_copy))
    finally:
        path.write_text(original)
    assert any(expected in v for v in found), found
