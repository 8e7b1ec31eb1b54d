"""An interactive controller over a motion graph, for the player (and for tests).

::

    ctl = Controller(graph, load_clips(graph), rng=7)
    ctl.request("walk")            # plans now; the cut happens at the end of the current node
    for _ in range(300):
        state = ctl.step()         # one FrameState per displayed frame
        draw(state.shown_world)    # or state.positions_world for hard cuts

Behaviour at the end of each node (decided when the node is entered, or again on a request):

* with a request for label ``L`` not yet reached: follow the cheapest plan to a node carrying
  ``L`` (:class:`~fvvgraph.graph.walk.Planner`, weights as in goal-directed walks);
* once ``L`` is reached: stay in ``L`` — continue the clip if it keeps ``L``, else take the
  cheapest edge that keeps it, else plan the cheapest way back to ``L``;
* without a request: a random edge (random mode, the default; seeded) or the clip's
  continuation, falling back to its cheapest transition (``toggle_random()`` switches).

Same graph, clips, seed and sequence of calls ⇒ the same frames.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import GraphError, InputError
from fvvgraph.graph.frames import blend_weights, check_clips
from fvvgraph.graph.model import Edge, MotionGraph
from fvvgraph.graph.roots import IDENTITY, RootTransform
from fvvgraph.graph.transition import Contacts, Shown, TransitionSequence, walk_transition
from fvvgraph.graph.walk import DwellPolicy, Planner, Walk, _rng, choose_successor

__all__ = ["Controller", "FrameState"]


@dataclass(frozen=True, eq=False)
class FrameState:
    """What to show for one frame.

    Attributes
    ----------
    step : int
        Frames shown before this one.
    node, clip : str
        Node id and clip name; ``frame`` is the clip's frame index.
    frame : int
    positions_world : (J, 3) float, metres
        The clip's frame moved by ``transform``.
    transform : RootTransform
        Accumulated root transform of the walk so far.
    next_node : str
        Node that follows when this node ends (may change on a request).
    next_transition : Edge or None
        The edge to ``next_node`` if it is a cut (None when the clip simply continues).
    frames_to_next : int
        Frames still to show in this node after this one.
    requested : str or None
        The label requested.
    reached : bool
        Whether this frame carries the requested label.
    blend_weight : float in [0, 1)
        Weight of ``blend_positions_world`` (the outgoing clip) inside a blend window, else 0.
    blend_positions_world : (J, 3) float, metres, or None
    shown_world : (J, 3) float, metres, or None
        What a blending player shows: inside the frames a transition changes (its blend and
        foot lock, :mod:`fvvgraph.graph.transition`) that transition's pose, else
        ``positions_world``.
    transition_frame : int
        Frames since the cut inside the frames a transition changes; -1 elsewhere.
    """

    step: int
    node: str
    clip: str
    frame: int
    positions_world: np.ndarray
    transform: RootTransform
    next_node: str
    next_transition: Edge | None
    frames_to_next: int
    requested: str | None
    reached: bool
    blend_weight: float
    blend_positions_world: np.ndarray | None
    shown_world: np.ndarray | None = None
    transition_frame: int = -1


class Controller:
    """Plays a motion graph frame by frame, steering towards requested labels.

    Parameters
    ----------
    graph : MotionGraph
        Pruned (a dead end raises :class:`GraphError` naming the node when reached).
    clips : mapping of name to Clip, or sequence of Clip
        Positions of the clips the graph uses (:func:`~fvvgraph.graph.frames.load_clips`).
    rng : Generator, int or None
        Seeds random mode.
    start : str, optional
        First node (default: the graph's first node).
    random : bool
        Start in random mode.
    cost_weight, length_weight : float
        Planner weights (per metre of transition cost, per second played).
    p_transition : float, optional
        Shorthand for the policy's ``p_transition``.
    policy : DwellPolicy, optional
        How random mode chooses its way out of each node (:class:`~fvvgraph.graph.walk.
        DwellPolicy`: by default at least 1 s in a clip after each transition, transitions
        weighted by their cost), as random walks do. A label request is served at once by the
        cheapest way there (the responsiveness ``fvvgraph quality`` measures), not held back
        by the dwell.
    walk : Walk, optional
        Play this walk first, node by node (a planned walk, for previews); afterwards the
        controller carries on as usual. Its first node is the start.
    start_transform : RootTransform
        Where the first clip is put.
    """

    def __init__(self, graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip], *,
                 rng: np.random.Generator | int | None = None, start: str | None = None,
                 random: bool = True, cost_weight: float = 1.0, length_weight: float = 1.0,
                 p_transition: float | None = None,
                 start_transform: RootTransform = IDENTITY,
                 policy: DwellPolicy | None = None, walk: Walk | None = None) -> None:
        if graph.nx.number_of_nodes() == 0:
            raise GraphError("cannot play an empty graph")
        if p_transition is not None and not 0.0 <= p_transition <= 1.0:
            raise InputError(f"p_transition must be in [0, 1], got {p_transition!r}")
        self.graph = graph
        self._clips = check_clips(graph, clips, (d for _, d in graph.nx.nodes(data="clip")))
        self._rng = _rng(rng)
        self._planner = Planner(graph, cost_weight=cost_weight, length_weight=length_weight)
        self._order = {n: k for k, n in enumerate(graph.nx.nodes)}
        policy = policy or DwellPolicy()
        if p_transition is not None:
            policy = DwellPolicy(policy.min_dwell_seconds, policy.quality_scale_mm, p_transition)
        self._policy = policy
        self._random = bool(random)
        self._requested: str | None = None
        self._plan: list[str] = []
        self._script: list[str] = []
        if walk is not None:
            from fvvgraph.graph.walk import check_walk

            check_walk(graph, walk)
            if start is not None and start != walk.nodes[0]:
                raise InputError(f"controller: 'start' {start!r} is not the walk's first node "
                                 f"{walk.nodes[0]!r}")
            start = walk.nodes[0]
            self._script = list(walk.nodes[1:])
        self._node = graph.check_node(start) if start is not None else next(iter(graph.nx.nodes))
        self._restart_dwell = False
        self._dwelt = graph.node_frames(self._node) / self._clips[
            graph.nx.nodes[self._node]["clip"]].fps
        self._offset = 0
        self._world = start_transform
        self._blend: tuple[Clip, int, RootTransform, np.ndarray] | None = None
        # The transition whose frames are on show, and the index of the next one to show.
        self._span: tuple[TransitionSequence, int] | None = None
        self._contacts = Contacts(self._clips)
        self._step = 0
        self._history = [self._node]
        self._next = self._decide()

    # -- state -------------------------------------------------------------------------------
    @property
    def node(self) -> str:
        """The node being played."""
        return self._node

    @property
    def requested(self) -> str | None:
        return self._requested

    @property
    def random(self) -> bool:
        return self._random

    @property
    def transform(self) -> RootTransform:
        return self._world

    @property
    def script(self) -> tuple[str, ...]:
        """Nodes of the walk given at construction still to play after the next one."""
        return tuple(self._script)

    @property
    def plan(self) -> tuple[str, ...]:
        """Nodes planned after the current one (the next first)."""
        return (self._next, *self._plan)

    def walk(self) -> Walk:
        """The walk played so far (nodes entered, cut to the frames shown)."""
        return Walk(tuple(self._history), "custom", {"controller": True}, max(self._step, 1))

    # -- commands ----------------------------------------------------------------------------
    def request(self, label: str | None) -> None:
        """Steer towards ``label`` (None: back to idle). Plans at once; the cut happens at the end
        of the current node. Unknown labels raise :class:`InputError`; a label the current node
        cannot reach raises :class:`NoPathError` and leaves the controller as it was."""
        if label is not None:
            self.graph.check_label(label)
        old = (self._requested, self._plan)
        self._requested = label
        self._plan = []
        try:
            self._next = self._decide()
        except Exception:
            self._requested, self._plan = old
            raise

    def toggle_random(self) -> bool:
        """Switch random mode (used when nothing is requested); returns the new mode."""
        self._random = not self._random
        if self._requested is None:
            self._next = self._decide()
        return self._random

    def step(self) -> FrameState:
        """Show the next frame and advance."""
        g = self.graph.nx
        data = g.nodes[self._node]
        frame = int(data["start"]) + self._offset
        clip = self._clips[data["clip"]]
        blend_pos = None
        weight = 0.0
        if self._blend is not None:
            src, src_next, src_world, w = self._blend
            blend_pos = src_world.apply(src.positions[min(src_next, src.n_frames - 1)])
            weight = float(w[0])
            self._blend = (src, src_next + 1, src_world, w[1:]) if len(w) > 1 else None
        edge = self.graph.edge(self._node, self._next)
        length = int(data["stop"]) - int(data["start"])
        positions = self._world.apply(clip.positions[frame])
        shown, span_frame = positions, -1
        on_show = self._span[0] if self._span is not None else None
        if self._span is not None:
            seq, m = self._span
            shown, span_frame = seq.shown[m], m
            self._span = (seq, m + 1) if m + 1 < seq.frames else None
        state = FrameState(
            step=self._step, node=self._node, clip=str(data["clip"]), frame=frame,
            positions_world=positions, transform=self._world,
            next_node=self._next, next_transition=edge if edge.is_transition else None,
            frames_to_next=length - self._offset - 1, requested=self._requested,
            reached=self._requested is not None and self._requested in data["labels"],
            blend_weight=weight, blend_positions_world=blend_pos, shown_world=shown,
            transition_frame=span_frame)
        self._step += 1
        self._offset += 1
        if self._offset == length:
            if edge.is_transition:
                self._blend = ((clip, int(data["stop"]), self._world, blend_weights(edge.blend))
                               if edge.blend > 0 else None)
                before = None
                if on_show is not None:  # cut while a transition's frames are on show:
                    # blend from what was shown (poses[1 + m] is its frame m).
                    before = Shown(on_show.poses[span_frame + 1:],
                                   on_show.planted[span_frame + 1:])
                nxt = walk_transition(self.graph, self._node, self._next, self._clips,
                                      world=self._world, contacts=self._contacts, shown=before)
                self._span = (nxt, 0) if nxt.frames > 0 else None
                self._world = self._world.compose(RootTransform(edge.yaw, *edge.offset))
                if self._restart_dwell:
                    self._dwelt = 0.0
            self._node = self._next
            self._dwelt += self.graph.node_frames(self._node) / self._clips[
                self.graph.nx.nodes[self._node]["clip"]].fps
            self._offset = 0
            self._history.append(self._node)
            self._next = self._decide()
        return state

    def frames(self, n: int) -> Iterator[FrameState]:
        """``n`` successive :meth:`step` results."""
        for _ in range(n):
            yield self.step()

    # -- policy ------------------------------------------------------------------------------
    def _successors(self, node: str) -> list[str]:
        succ = sorted(self.graph.nx.successors(node), key=self._order.__getitem__)
        if not succ:
            raise GraphError(f"node {node!r} has no way out (prune the graph first)")
        return succ

    def _cheapest(self, node: str, options: list[str]) -> str:
        g = self.graph.nx
        cont = [s for s in options if g.edges[node, s]["kind"] == "continuation"]
        if cont:
            return cont[0]
        return min(options, key=lambda s: g.edges[node, s]["cost"])

    def _decide(self) -> str:
        node = self._node
        succ = self._successors(node)
        self._restart_dwell = True  # a cut on the way to a request counts as chosen
        if self._script and self._requested is None:
            return self._script.pop(0)
        label = self._requested
        if label is not None:
            if label in self.graph.nx.nodes[node]["labels"]:
                keep = [s for s in succ if label in self.graph.nx.nodes[s]["labels"]]
                if keep:
                    self._plan = []
                    return self._cheapest(node, keep)
                path = self._planner.plan([label], node, include_start=False)
            elif self._plan and self._plan[0] in succ:
                return self._plan.pop(0)
            else:
                path = self._planner.plan([label], node)
            self._plan = path[2:]
            return path[1]
        if self._random:
            nxt, chosen = choose_successor(self.graph, node, succ, self._dwelt, self._policy,
                                           self._rng)
            self._restart_dwell = chosen
            return nxt
        return self._cheapest(node, succ)
