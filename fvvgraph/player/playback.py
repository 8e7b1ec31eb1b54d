"""Playback over the graph's interactive controller: cut or blend at transitions, label requests.

:class:`Playback` steps a :class:`fvvgraph.graph.controller.Controller` one frame at a time and
decides what pose to show. At a transition it can

* **cut** — show the target clip's frame at once (how FVV meshes will be sequenced), or
* **blend** — for the transition's blend length, cross-fade from the frames the source clip would
  have played to the target's, with *root alignment*, and keep planted feet locked over the
  blend and a little after (:mod:`fvvgraph.graph.transition`: the frames the exports bake and
  ``fvvgraph quality`` measures).

Root motion accumulates in the controller (each transition composes its floor transform).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fvvgraph.errors import GraphError, InputError
from fvvgraph.graph.blend import blend_poses, facing_yaw, root_point
from fvvgraph.skeleton import SkeletonLayout

if TYPE_CHECKING:
    from fvvgraph.graph.controller import Controller, FrameState

__all__ = [
    "TRANSITIONS",
    "Playback",
    "PlayedFrame",
    "blend_poses",
    "check_playable",
    "facing_yaw",
    "root_point",
]

log = logging.getLogger(__name__)

#: What happens at a transition.
TRANSITIONS = ("cut", "blend")

@dataclass(frozen=True, eq=False)
class PlayedFrame:
    """One frame as the player shows it.

    Attributes
    ----------
    state : FrameState
        What the controller said for this frame (clip, frame, next transition, request …).
    positions : (J, 3) float64, metres
        The pose drawn: the controller's world positions, or the blend inside a blend window.
    blending : bool
        Whether ``positions`` is a blend.
    """

    state: FrameState
    positions: np.ndarray
    blending: bool


class Playback:
    """Drives a controller: label requests (by key), random walk, cut or blend, goal sequences.

    Parameters
    ----------
    controller : Controller
        The graph's interactive controller (it holds the graph and clips).
    layout : SkeletonLayout
        Layout of the clips' joints (for blending and proxies).
    transition : {'cut', 'blend'}
    goals : sequence of str
        Labels to request one after the other: the next is requested once the current one is
        reached (a goal-directed walk for previews). Empty: nothing requested.
    """

    def __init__(self, controller: Controller, layout: SkeletonLayout, *,
                 transition: str = "cut", goals: Sequence[str] = ()) -> None:
        self.controller = controller
        self.layout = layout
        self.transition = _check_transition(transition)
        self.labels: tuple[str, ...] = tuple(controller.graph.labels)
        # Keys 1-9 request the graph's labels in sorted order, 0 cancels the request.
        self.label_keys: dict[str, str] = {str(k + 1): lab for k, lab in enumerate(self.labels[:9])}
        self._goals = list(goals)
        for goal in self._goals:
            controller.graph.check_label(goal)
        if self._goals:
            self.request(self._goals.pop(0))
        self._current = self._play(controller.step())
        self._after_frame()

    @property
    def current(self) -> PlayedFrame:
        """The frame on show."""
        return self._current

    @property
    def goals(self) -> tuple[str, ...]:
        """Labels still to request after the current request."""
        return tuple(self._goals)

    def request(self, label: str | None) -> None:
        """Request ``label`` (None cancels); raises :class:`NoPathError` if it cannot be reached."""
        self.controller.request(label)

    def request_key(self, key: str) -> str | None:
        """Request the label bound to digit ``key`` ('0' cancels); returns it (None if unbound)."""
        if key == "0":
            self._goals.clear()
            self.request(None)
            return None
        label = self.label_keys.get(key)
        if label is not None:
            self._goals.clear()
            self.request(label)
        return label

    def toggle_random(self) -> bool:
        """Switch the controller's random walk (used while nothing is requested)."""
        return self.controller.toggle_random()

    def set_transition(self, transition: str) -> None:
        """Switch between ``'cut'`` and ``'blend'``."""
        self.transition = _check_transition(transition)

    def toggle_transition(self) -> str:
        self.transition = "blend" if self.transition == "cut" else "cut"
        return self.transition

    def advance(self, frames: int = 1) -> PlayedFrame:
        """Step ``frames`` frames (0 leaves the frame on show) and return the one now shown."""
        if frames < 0:
            raise InputError(f"playback: can only advance forwards, got {frames}")
        for _ in range(int(frames)):
            self._current = self._play(self.controller.step())
            self._after_frame()
        return self._current

    def _play(self, state: FrameState) -> PlayedFrame:
        if (self.transition == "blend" and state.shown_world is not None
                and state.transition_frame >= 0):
            return PlayedFrame(state, np.asarray(state.shown_world, dtype=np.float64), True)
        return PlayedFrame(state, np.asarray(state.positions_world, dtype=np.float64), False)

    def _after_frame(self) -> None:
        state = self._current.state
        if state.reached and self._goals and state.requested == self.controller.requested:
            self.request(self._goals.pop(0))

    def hud_lines(self, *, speed: float, playing: bool, fps: float | None, mode: str,
                  camera: str) -> tuple[str, ...]:
        """The HUD's text for the frame on show (clip and frame, next transition, request, keys)."""
        st = self._current.state
        lines = [f"clip {st.clip}  frame {st.frame}  node {st.node}"]
        if st.next_transition is not None:
            edge = st.next_transition
            lines.append(f"next: cut to {st.next_node} in {st.frames_to_next + 1} f "
                         f"(cost {edge.cost:.2f} m, blend {edge.blend} f)")
        else:
            lines.append(f"next: continue into {st.next_node}")
        mode_text = "random walk" if self.controller.random else "cheapest continuation"
        left = len(self.controller.script)
        if left:
            mode_text = f"playing the planned walk, {left} nodes to go"
        if st.requested is None:
            lines.append(f"request: none ({mode_text})")
        else:
            queued = f", then {' > '.join(self._goals)}" if self._goals else ""
            lines.append(f"request: {st.requested} ({'reached' if st.reached else 'on the way'}"
                         f"{queued})")
        blend = " (blending)" if self._current.blending else ""
        rate = f"{fps:5.1f} fps" if fps is not None else "offscreen"
        lines.append(f"{self.transition}{blend}  {mode}  {camera}  x{speed:g}  "
                     f"{'playing' if playing else 'paused'}  {rate}")
        keys = "  ".join(f"{k} {lab}" for k, lab in self.label_keys.items())
        lines.append(f"keys: {keys}  0 none  R random")
        lines.append("Space pause  . step  +/- speed  C cut/blend  P proxy  O orbit  Esc quit")
        return tuple(lines)


def _check_transition(transition: str) -> str:
    if transition not in TRANSITIONS:
        raise InputError(f"'transition' must be one of {list(TRANSITIONS)}, got {transition!r}")
    return transition


def check_playable(graph: object, source: str = "graph") -> None:
    """Raise :class:`GraphError` unless ``graph`` (a MotionGraph) has a component to play.

    Playable means at least one node and no node without a way out (a pruned graph).
    """
    g = graph.nx  # type: ignore[attr-defined]
    if g.number_of_nodes() == 0:
        raise GraphError(f"{source}: no playable component: the graph has no nodes "
                         "(did pruning remove everything? build it with more match points)")
    stuck = [n for n in g.nodes if g.out_degree(n) == 0]
    if stuck:
        raise GraphError(f"{source}: no playable component: node {stuck[0]!r} has no way out "
                         f"({len(stuck)} dead end(s)); prune the graph (fvvgraph build prunes "
                         "by default)")
