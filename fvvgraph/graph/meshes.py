"""Reconstructed meshes bound to a graph: the one loader the player, quality and exports share.

:func:`bind_meshes` indexes ``MESHES/<take>/*`` (:mod:`fvvgraph.io.meshseq`) for every take of
the graph and checks two things before anything reads a mesh for real:

* every frame the graph needs has its mesh — by default the frames
  :func:`~fvvgraph.graph.budget.frame_budget` says to reconstruct (every node's frames, widened
  by the blends' handles), or only what given walks play; a missing one raises
  :class:`InputError` naming the take and frames, unless ``missing='skip'``;
* each mesh stands where its skeleton stands: per frame, the mesh's vertex centroid against the
  skeleton's joint centroid (at most :data:`CENTROID_TOLERANCE` apart) and the mesh's height
  against the skeleton's (a ratio within :data:`HEIGHT_RATIO`). A mesh in another unit, world or
  frame numbering is refused with the offset found.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError, input_error
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.walk import Walk
from fvvgraph.io.meshseq import MeshData, MeshFrames, check_mesh_frames, mesh_frames, read_mesh

__all__ = ["CENTROID_TOLERANCE", "HEIGHT_RATIO", "BoundMeshes", "bind_meshes",
           "check_alignment", "needed_take_frames"]

#: Metres a mesh's vertex centroid may stand from its skeleton's joint centroid. A performer's
#: surface centroid sits within about 0.1 m of the joints' (a skirt's swing or an arm out moves
#: it a few cm); a mesh in the wrong world or from the wrong frame of a walk is off by far more.
CENTROID_TOLERANCE = 0.3
#: Mesh height over skeleton height (vertical extents) accepted: the surface reaches past the
#: head and feet joints (about 1.1 here); centimetres or millimetres read as metres give 100
#: or 1000.
HEIGHT_RATIO = (0.8, 1.6)


def needed_take_frames(graph: MotionGraph, walks: Iterable[Walk] | None = None, *,
                       handles: int | None = None) -> dict[str, tuple[int, ...]]:
    """Take frames to reconstruct, per take: :func:`~fvvgraph.graph.budget.frame_budget`'s
    ranges (every node, or what ``walks`` play; widened by ``handles``, by default the
    graph's longest blend)."""
    from fvvgraph.graph.budget import frame_budget

    budget = frame_budget(graph, walks, handles=handles)
    return {t.take: tuple(f for a, b in t.ranges for f in range(a, b)) for t in budget.takes
            if t.ranges}


@dataclass(frozen=True)
class BoundMeshes:
    """Mesh files of the graph's takes, checked against its skeletons.

    Attributes
    ----------
    root : Path
        The ``MESHES`` folder.
    indexes : mapping of take to MeshFrames
    needed : mapping of take to tuple of int
        Take frames that were required.
    missing : mapping of take to tuple of int
        Needed frames without a mesh (only with ``missing='skip'``).
    """

    root: Path
    graph: MotionGraph
    indexes: Mapping[str, MeshFrames]
    needed: Mapping[str, tuple[int, ...]]
    missing: Mapping[str, tuple[int, ...]] = field(default_factory=dict)

    def path(self, clip: str, frame: int) -> Path | None:
        """The mesh file of clip frame ``frame`` of ``clip`` (None if it has none)."""
        info = self.graph.clip(clip)
        index = self.indexes.get(info.take_name)
        return None if index is None else index.files.get(info.take_start + int(frame))

    def take_frame(self, clip: str, frame: int) -> tuple[str, int]:
        """``(take, take frame)`` of clip frame ``frame``."""
        info = self.graph.clip(clip)
        return info.take_name, info.take_start + int(frame)

    def read(self, clip: str, frame: int) -> MeshData:
        """The mesh of clip frame ``frame``; raises :class:`InputError` if it has none."""
        path = self.path(clip, frame)
        if path is None:
            take, tf = self.take_frame(clip, frame)
            raise input_error(self.root / take, f"take '{take}': no mesh for take frame {tf} "
                              f"(clip '{clip}' frame {frame})")
        return read_mesh(path)

    @property
    def frames(self) -> int:
        """Mesh files bound (needed and present)."""
        return sum(len(v) for v in self.needed.values()) - sum(len(v)
                                                              for v in self.missing.values())


def check_alignment(mesh_vertices: np.ndarray, joints: np.ndarray, *, where: str) -> None:
    """Refuse a mesh that does not stand where its skeleton stands.

    Parameters
    ----------
    mesh_vertices : (V, 3) float, metres
    joints : (J, 3) float, metres (NaN joints ignored)
    where : str
        The file, take and frame, for the message.
    """
    v = np.asarray(mesh_vertices, dtype=np.float64)
    p = np.asarray(joints, dtype=np.float64)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 2:
        return  # nothing to stand against
    offset = v.mean(axis=0) - p.mean(axis=0)
    distance = float(np.linalg.norm(offset))
    skeleton_height = float(np.ptp(p[:, 1]))
    ratio = float(np.ptp(v[:, 1])) / skeleton_height if skeleton_height > 0 else 1.0
    if distance > CENTROID_TOLERANCE:
        raise InputError(
            f"{where}: the mesh stands {distance:.2f} m from its skeleton (centroid offset "
            f"x={offset[0]:+.3f} y={offset[1]:+.3f} z={offset[2]:+.3f} m; at most "
            f"{CENTROID_TOLERANCE} m): is it in the skeleton's world, in metres, named by take "
            "frame?")
    lo, hi = HEIGHT_RATIO
    if not lo <= ratio <= hi:
        raise InputError(
            f"{where}: the mesh is {ratio:.2f} times as tall as its skeleton (expected "
            f"{lo}-{hi}): is it in metres?")


def bind_meshes(graph: MotionGraph, root: str | os.PathLike[str],
                clips: Mapping[str, Clip] | Sequence[Clip], *,
                walks: Iterable[Walk] | None = None,
                needed: Mapping[str, Iterable[int]] | None = None, missing: str = "error",
                align: bool = True, what: str = "the graph",
                progress: Callable[[int], None] | None = None) -> BoundMeshes:
    """Index and check the meshes of ``graph``'s takes under ``root``.

    Parameters
    ----------
    graph : MotionGraph
    root : path
        ``MESHES`` folder: ``root/<take>/<name><take frame>.ply|obj``.
    clips : mapping of name to Clip, or sequence of Clip
        The clips the graph's nodes use (their skeletons are what the meshes are checked
        against).
    walks : iterable of Walk, optional
        Require only the frames these walks play (with handles).
    needed : mapping of take to take frames, optional
        Require exactly these (overrides ``walks``).
    missing : {'error', 'skip'}
    align : bool
        Check every needed mesh against its skeleton (reads each mesh once).
    what : str
        Who needs the frames, for the messages.
    progress : callable, optional
        Called with 1 per mesh checked.

    Raises
    ------
    InputError
        A needed frame without a mesh (``missing='error'``), an unreadable or misaligned mesh:
        the message names the file, the take and the frame.
    """
    from fvvgraph.graph.frames import check_clips

    used = sorted(set(str(c) for _, c in graph.nx.nodes(data="clip")))
    table = check_clips(graph, clips, used)
    folder = Path(root)
    if not folder.is_dir():
        raise input_error(folder, "no such folder of meshes (expected MESHES/<take>/*.ply)")
    want = ({t: tuple(sorted(set(int(f) for f in frames))) for t, frames in needed.items()}
            if needed is not None else needed_take_frames(graph, walks))
    by_take: dict[str, list[str]] = {}
    for name in used:
        by_take.setdefault(graph.clip(name).take_name, []).append(name)
    takes = {c.take_name for c in graph.clips}
    unknown = sorted(set(want) - takes)
    if unknown:
        raise InputError(f"meshes: takes {unknown} are not in the graph (takes: "
                         f"{sorted(takes)})")
    indexes: dict[str, MeshFrames] = {}
    absent: dict[str, tuple[int, ...]] = {}
    for take, frames in want.items():
        index = mesh_frames(folder, take)
        gone = check_mesh_frames(index, frames, missing=missing, what=what)
        if gone:
            absent[take] = tuple(gone)
        indexes[take] = index
    tick = progress or (lambda n: None)
    if align:
        for take, frames in want.items():
            for tf in frames:
                path = indexes[take].files.get(tf)
                if path is None:
                    continue
                clip, f = _clip_frame(graph, by_take.get(take, []), tf)
                if clip is None:
                    raise input_error(path, f"take '{take}' frame {tf} is in no clip of the "
                                      "graph")
                mesh = read_mesh(path)
                check_alignment(mesh.vertices, table[clip].positions[f],
                                where=f"{path}: take '{take}' frame {tf}")
                tick(1)
    return BoundMeshes(folder, graph, indexes, want, absent)


def _clip_frame(graph: MotionGraph, names: list[str], take_frame: int) -> tuple[str | None, int]:
    for name in names:
        info = graph.clip(name)
        f = take_frame - info.take_start
        if 0 <= f < info.frames:
            return name, f
    return None, -1
