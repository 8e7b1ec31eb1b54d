"""The player over reconstructed mesh sequences: frames streamed from disk, cut or dissolved.

:class:`MeshPlayer` plays the graph exactly as the skeleton player does (same controller, keys,
goal and random walks) and draws, for each frame, the reconstructed mesh of the take frame on
show, moved by the walk's root transform. At a transition it cuts; in ``blend`` mode it
*cross-dissolves* over the transition's blend frames between the mesh the source clip would
have played next and the target's — the meshes' topologies differ, so their vertices cannot be
blended, but two images can: each is drawn whole (floor, character, HUD) and mixed per pixel
with the controller's blend weight, a film editor's dissolve, in the world where the root
transform puts each clip. ``P`` cycles mesh → skeleton → proxy.

Frames come through a :class:`MeshStream`: a byte-bounded cache of decoded meshes filled by one
reader thread ahead of the playhead (the rest of the node on show and the first frames of the
node it cuts to next), so memory stays within ``budget`` bytes whatever the sequence's length,
and a frame the reader has not reached yet is read on the spot.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fvvgraph.errors import InputError
from fvvgraph.graph.roots import RootTransform
from fvvgraph.io.meshseq import MeshData, read_mesh
from fvvgraph.player.mesh_renderer import MeshScene
from fvvgraph.player.scene import Scene
from fvvgraph.player.session import Player

if TYPE_CHECKING:
    import moderngl

    from fvvgraph.clip import Clip
    from fvvgraph.graph.meshes import BoundMeshes
    from fvvgraph.graph.model import MotionGraph
    from fvvgraph.player.renderer import Renderer

__all__ = ["DEFAULT_BUDGET", "LOOKAHEAD", "MeshPlayer", "MeshStream", "make_mesh_player"]

#: Bytes of decoded meshes a stream keeps (about 190 frames of 50k triangles).
DEFAULT_BUDGET = 256 * 2**20
#: Frames read ahead of the playhead.
LOOKAHEAD = 24


class MeshStream:
    """Decoded meshes by file, read ahead on one thread, at most ``budget`` bytes kept.

    Parameters
    ----------
    budget : int, bytes
        Least-recently-used meshes are dropped beyond it (the one in use never is).
    """

    def __init__(self, budget: int = DEFAULT_BUDGET) -> None:
        if not budget > 0:
            raise InputError(f"mesh stream: 'budget' must be a positive number of bytes, got "
                             f"{budget!r}")
        self.budget = int(budget)
        self._cache: OrderedDict[Path, MeshData] = OrderedDict()
        self._pending: dict[Path, Future[MeshData]] = {}
        self._bytes = 0
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fvvgraph-meshes")
        #: Meshes read on the spot because the reader had not reached them (a stall).
        self.misses = 0
        self.peak_bytes = 0

    @property
    def cached_bytes(self) -> int:
        return self._bytes

    def _store(self, path: Path, mesh: MeshData) -> None:
        with self._lock:
            if path in self._cache:
                return
            self._cache[path] = mesh
            self._bytes += mesh.nbytes
            while self._bytes > self.budget and len(self._cache) > 1:
                _, old = self._cache.popitem(last=False)
                self._bytes -= old.nbytes
            self.peak_bytes = max(self.peak_bytes, self._bytes)

    def _read(self, path: Path) -> MeshData:
        mesh = read_mesh(path)
        mesh.shading_normals  # noqa: B018 - computed on the reader thread, not the drawing one
        self._store(path, mesh)
        return mesh

    def prefetch(self, paths: Iterable[Path]) -> None:
        """Queue ``paths`` for the reader (those cached or queued already are skipped)."""
        for path in paths:
            with self._lock:
                known = path in self._cache or path in self._pending
            if not known:
                future = self._pool.submit(self._read, path)
                self._pending[path] = future
                future.add_done_callback(self._forget(path))

    def _forget(self, path: Path) -> Callable[[Future[MeshData]], None]:
        def done(_: Future[MeshData]) -> None:
            self._pending.pop(path, None)

        return done

    def get(self, path: Path) -> MeshData:
        """The mesh of ``path``: cached, awaited from the reader, or read now."""
        with self._lock:
            mesh = self._cache.get(path)
            if mesh is not None:
                self._cache.move_to_end(path)
                return mesh
        future = self._pending.get(path)
        if future is not None:
            return future.result()
        self.misses += 1
        return self._read(path)

    def close(self) -> None:
        """Stop the reader and drop the cache."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        with self._lock:
            self._cache.clear()
            self._bytes = 0


class MeshPlayer(Player):
    """A :class:`~fvvgraph.player.session.Player` that draws reconstructed meshes.

    Parameters
    ----------
    meshes : BoundMeshes
        :func:`fvvgraph.graph.meshes.bind_meshes` of the graph (checked before play).
    stream : MeshStream, optional
    Other parameters
        As :class:`Player` (``mode`` starts as ``'mesh'``).
    """

    _MODES = ("mesh", "skeleton", "proxy")

    def __init__(self, playback: Any, fps: float, meshes: BoundMeshes, *,
                 stream: MeshStream | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("mode", "mesh")
        super().__init__(playback, fps, **kwargs)
        self.meshes = meshes
        self.stream = stream or MeshStream()
        self._outgoing: tuple[str, int, RootTransform] | None = None
        self._previous = playback.current.state
        self._note = ""

    def _toggle_mode(self) -> None:
        self.mode = self._MODES[(self._MODES.index(self.mode) + 1) % len(self._MODES)]

    def renderer(self, ctx: moderngl.Context, size: tuple[int, int], *,
                 samples: int = 0) -> Renderer:
        from fvvgraph.player.mesh_renderer import MeshRenderer

        return MeshRenderer(ctx, size, samples=samples)

    def _track_outgoing(self) -> None:
        """Follow the source clip on past a cut for as long as the blend weights it (frames
        advance one a step, also when a redraw steps several)."""
        state, prev = self.playback.current.state, self._previous
        if state.step == prev.step:
            return
        gone = state.step - prev.step
        if state.blend_weight <= 0:
            self._outgoing = None
        elif state.node != prev.node:
            self._outgoing = (prev.clip, prev.frame + gone, prev.transform)
        elif self._outgoing is not None:
            clip, frame, world = self._outgoing
            self._outgoing = (clip, frame + gone, world)
        self._previous = state

    def _path(self, clip: str, frame: int) -> Path:
        last = self.meshes.graph.clip(clip).frames - 1
        path = self.meshes.path(clip, min(frame, last))
        if path is None:
            take, tf = self.meshes.take_frame(clip, frame)
            raise InputError(f"{self.meshes.root / take}: take '{take}': no mesh for take frame "
                             f"{tf} (clip '{clip}' frame {frame}), which the player shows")
        return path

    def _ahead(self) -> list[Path]:
        """The files the next :data:`LOOKAHEAD` frames will most likely show."""
        state = self.playback.current.state
        g = self.meshes.graph.nx
        out = []
        stop = int(g.nodes[state.node]["stop"])
        for f in range(state.frame + 1, min(stop, state.frame + 1 + LOOKAHEAD)):
            out.append(self.meshes.path(state.clip, f))
        left = LOOKAHEAD - len(out)
        if left > 0 and state.next_node in g.nodes:
            nxt = g.nodes[state.next_node]
            for f in range(int(nxt["start"]), min(int(nxt["stop"]), int(nxt["start"]) + left)):
                out.append(self.meshes.path(str(nxt["clip"]), f))
            if state.next_transition is not None:  # the source played on under the dissolve
                for k in range(int(state.next_transition.blend)):
                    out.append(self.meshes.path(state.clip, stop + k))
        return [p for p in out if p is not None]

    def scene(self, *, fps: float | None = None) -> Scene:
        if self.mode != "mesh":
            return super().scene(fps=fps)
        self._track_outgoing()
        state = self.playback.current.state
        incoming = self.stream.get(self._path(state.clip, state.frame))
        outgoing, outgoing_model, weight, note = None, None, 0.0, ""
        if self.playback.transition == "blend" and self._outgoing is not None:
            clip, frame, world = self._outgoing
            weight = float(state.blend_weight)
            outgoing = self.stream.get(self._path(clip, frame))
            outgoing_model = world.matrix()
            take, tf = self.meshes.take_frame(clip, min(frame,
                                                        self.meshes.graph.clip(clip).frames - 1))
            note = f"  dissolving from take {take} frame {tf} ({100 * weight:.0f}%)"
        self.stream.prefetch(self._ahead())
        hud: tuple[str, ...] = ()
        if self.show_hud:
            hud = self.playback.hud_lines(speed=self.clock.speed, playing=self.clock.playing,
                                          fps=fps, mode=self.mode, camera=self.camera_mode)
            take, tf = self.meshes.take_frame(state.clip, state.frame)
            line = (f"mesh: take {take} frame {tf}, {incoming.n_triangles / 1000:.1f}k "
                    f"triangles{note}")
            hud = (hud[0], line, *hud[1:], *((self.notice,) if self.notice else ()))
        return MeshScene(joints=self.playback.current.positions, layout=self.playback.layout,
                         camera=self.camera(), hud=hud,
                         grid_origin=(float(self._target[0]), float(self._target[2])),
                         mesh=incoming, model=state.transform.matrix(), outgoing=outgoing,
                         outgoing_model=outgoing_model, outgoing_weight=weight)

    def close(self) -> None:
        """Stop the mesh reader."""
        self.stream.close()


def make_mesh_player(graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip],
                     meshes: BoundMeshes, *, budget: int = DEFAULT_BUDGET, **kwargs: Any
                     ) -> MeshPlayer:
    """A :class:`MeshPlayer` over ``graph``: :func:`~fvvgraph.player.session.make_player`'s
    parameters (``mode`` defaults to ``'mesh'``), the bound meshes and the stream's ``budget``
    in bytes."""
    from fvvgraph.player.session import make_player

    if meshes.graph is not graph:
        raise InputError("mesh player: the meshes were bound to another graph")
    kwargs.setdefault("mode", "mesh")
    mode = kwargs.pop("mode")
    plain = make_player(graph, clips, mode="skeleton", **kwargs)
    player = MeshPlayer(plain.playback, plain.fps, meshes, stream=MeshStream(budget),
                        mode=mode, camera=plain.camera_mode, speed=plain.clock.speed,
                        hud=plain.show_hud)
    return player
