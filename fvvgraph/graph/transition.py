"""What a cut shows: the blend and the foot lock over the frames the graph plays after it.

A transition ``u → v`` changes the frames shown after the cut: for the edge's ``blend`` frames
the source's continuation is cross-faded into the target's, and for up to
:data:`~fvvgraph.graph.blend.FOOT_LOCK_SECONDS` more (as long as the graph plays the target on
by continuations) planted feet stay pinned and are let go in the air
(:func:`fvvgraph.graph.blend.lock_transition`). :func:`edge_transition` computes those frames for
one edge — what ``fvvgraph quality`` measures, what the USD library bakes per edge — and
:func:`walk_transition` the same inside a walk, where the source may itself still be inside the
previous transition's frames (the walk then blends from what it showed, so nothing pops).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.graph.blend import (
    FOOT_LOCK_SECONDS,
    TransitionSequence,
    foot_contacts,
    lock_transition,
    span_frames,
)
from fvvgraph.graph.model import CONTINUATION, MotionGraph
from fvvgraph.graph.roots import IDENTITY, RootTransform

__all__ = ["Contacts", "Shown", "edge_transition", "played_on", "walk_transition"]


class Contacts:
    """Foot contacts per clip (:func:`~fvvgraph.graph.blend.foot_contacts`), computed once."""

    def __init__(self, clips: Mapping[str, Clip]) -> None:
        self._clips = clips
        self._cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, name: str) -> np.ndarray:
        """``(F, K) bool``: where the clip's foot joints are planted."""
        if name not in self._cache:
            self._cache[name] = foot_contacts(self._clips[name])
        return self._cache[name][1]


def played_on(graph: MotionGraph, node: str, count: int) -> list[tuple[str, int]]:
    """``(clip, frame)`` of up to ``count`` frames the graph plays from ``node``'s start when it
    only follows continuations (within a clip, or into the next clip of the same take)."""
    g = graph.nx
    out: list[tuple[str, int]] = []
    seen: set[str] = set()
    while len(out) < count and node not in seen:
        seen.add(node)
        d = g.nodes[node]
        start, stop = int(d["start"]), int(d["stop"])
        out.extend((str(d["clip"]), f) for f in range(start, min(stop, start + count - len(out))))
        nxt = [v for v in g.successors(node) if g.edges[node, v]["kind"] == CONTINUATION]
        if not nxt:
            break
        node = nxt[0]
    return out


@dataclass(frozen=True, eq=False)
class Shown:
    """Frames a walk shows that a transition changed, to blend the next cut from.

    Attributes
    ----------
    poses : (M, J, 3) float, metres, world
        What is shown from the walk frame ``start`` on.
    planted : (M, K) bool
    """

    poses: np.ndarray
    planted: np.ndarray


def _sequence(clips: Mapping[str, Clip], contacts: Contacts,
              frames: list[tuple[str, int]], world: RootTransform,
              ) -> tuple[np.ndarray, np.ndarray]:
    poses = np.stack([clips[c].positions[f] for c, f in frames])
    flags = np.stack([contacts(c)[f] for c, f in frames])
    return world.apply(poses), flags


def walk_transition(graph: MotionGraph, u: str, v: str, clips: Mapping[str, Clip], *,
                    world: RootTransform = IDENTITY, contacts: Contacts | None = None,
                    shown: Shown | None = None) -> TransitionSequence:
    """The frames around the cut ``u → v`` with ``u``'s clip placed by ``world``.

    Parameters
    ----------
    graph : MotionGraph
    u, v : str
        A transition of the graph.
    clips : mapping of name to Clip
    world : RootTransform
        Where the walk puts ``u``'s clip (the result is in the same world).
    contacts : Contacts, optional
        Shared between calls to compute each clip's contacts once.
    shown : Shown, optional
        When the walk is still inside an earlier transition's frames at this cut: what it shows
        from ``u``'s last frame on (``poses[0]`` is that frame; the rest is what it would show
        next). Default: ``u``'s clip as captured.

    Returns
    -------
    TransitionSequence
        ``frames`` = :func:`~fvvgraph.graph.blend.span_frames` of the edge's blend and what
        the graph plays on from ``v`` by continuations.
    """
    contacts = contacts or Contacts(clips)
    edge = graph.edge(u, v)
    du, dv = graph.nx.nodes[u], graph.nx.nodes[v]
    src = clips[du["clip"]]
    fps = src.fps
    blend = int(edge.blend)
    want = blend + round(FOOT_LOCK_SECONDS * fps) + 1
    ahead = played_on(graph, v, want)
    given = next((k for k, (c, _) in enumerate(ahead) if c not in clips), len(ahead))
    ahead = ahead[:given]  # as far as the clips given go
    n = span_frames(blend, fps, len(ahead) - 1)
    dst_name, last = str(dv["clip"]), clips[str(dv["clip"])].n_frames - 1
    while len(ahead) < n + 1:  # a hand-edited node shorter than its blend: hold its clip
        ahead.append((dst_name, min(ahead[-1][1] + 1, last) if ahead else int(dv["start"])))
    incoming, incoming_planted = _sequence(clips, contacts, ahead[:n + 1],
                                           world.compose(RootTransform(edge.yaw, *edge.offset)))
    stop, src_last = int(du["stop"]), src.n_frames - 1
    raw = [(str(du["clip"]), min(f, src_last)) for f in range(stop - 1, stop + blend)]
    src_poses, src_planted = _sequence(clips, contacts, raw, world)
    if shown is not None:
        k = min(len(shown.poses), blend + 1)
        src_poses[:k] = shown.poses[:k]
        src_planted[:k] = shown.planted[:k]
    return lock_transition(src_poses[0], src_planted[0], src_poses[1:], src_planted[1:],
                           incoming, incoming_planted, src.layout)


def edge_transition(graph: MotionGraph, u: str, v: str, clips: Mapping[str, Clip], *,
                    contacts: Contacts | None = None) -> TransitionSequence:
    """:func:`walk_transition` of one edge on its own, in ``u``'s clip space (``u`` played as
    captured up to the cut): the frames ``fvvgraph quality`` measures and exports bake."""
    return walk_transition(graph, u, v, clips, contacts=contacts)
