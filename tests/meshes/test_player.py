"""The player over reconstructed meshes: streamed, cut or dissolved at transitions, HUD, memory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import Clip
from fvvgraph.graph.meshes import bind_meshes
from fvvgraph.graph.model import MotionGraph
from fvvgraph.io.meshseq import read_mesh
from fvvgraph.player.context import display_available
from fvvgraph.player.mesh_renderer import MeshScene
from fvvgraph.player.meshes import MeshStream, make_mesh_player
from fvvgraph.studio.reconstruct import SKIRT_COLOUR

pytestmark = pytest.mark.network


@pytest.fixture(scope="module")
def bound(graph: MotionGraph, clips: dict[str, Clip], meshes: Path):  # type: ignore[no-untyped-def]
    return bind_meshes(graph, meshes, clips)


def _play(graph: MotionGraph, clips: dict[str, Clip], bound, transition: str,  # type: ignore[no-untyped-def]
          frames: int = 200) -> list[tuple[MeshScene, object]]:
    player = make_mesh_player(graph, clips, bound, rng=3, transition=transition)
    out = []
    for _ in range(frames):
        scene = player.update(1.0 / player.fps)
        assert isinstance(scene, MeshScene)
        out.append((scene, player.playback.current.state))
    player.close()
    return out


def test_each_frame_shows_its_take_frames_mesh_moved_by_the_walk(graph, clips, bound) -> None:  # type: ignore[no-untyped-def]
    for scene, state in _play(graph, clips, bound, "cut", 120):
        take, frame = bound.take_frame(state.clip, state.frame)
        assert scene.mesh is not None
        assert np.array_equal(scene.mesh.vertices, read_mesh(bound.path(state.clip,
                                                                        state.frame)).vertices)
        assert np.array_equal(scene.model, state.transform.matrix())
        assert scene.outgoing is None  # a cut
        assert f"mesh: take {take} frame {frame}," in scene.hud[1]


def test_a_blend_dissolves_from_the_source_played_on(graph, clips, bound) -> None:  # type: ignore[no-untyped-def]
    played = _play(graph, clips, bound, "blend")
    dissolving = [(s, st) for s, st in played if s.outgoing is not None]
    assert dissolving, "the walk crossed a transition with a blend"
    weights = [s.outgoing_weight for s, _ in dissolving]
    assert all(0.0 < w < 1.0 for w in weights)
    scene, state = dissolving[0]
    # the first dissolving frame shows the source's next frame, under the source's transform
    before = played[played.index((scene, state)) - 1][1]
    assert before.node != state.node
    expected = read_mesh(bound.path(before.clip, min(before.frame + 1, 89))).vertices
    assert np.array_equal(scene.outgoing.vertices, expected)
    assert np.array_equal(scene.outgoing_model, before.transform.matrix())
    assert "dissolving from take test frame" in scene.hud[1]


def test_the_stream_keeps_to_its_budget(graph, clips, bound) -> None:  # type: ignore[no-untyped-def]
    one = read_mesh(next(iter(bound.indexes["test"].files.values()))).nbytes
    budget = 6 * one
    player = make_mesh_player(graph, clips, bound, rng=1, transition="blend", budget=budget)
    for _ in range(150):
        player.update(1.0 / player.fps)
        assert player.stream.cached_bytes <= budget + 2 * one
    assert player.stream.peak_bytes <= budget + 2 * one
    player.close()
    with pytest.raises(Exception, match="budget"):
        MeshStream(0)


def test_keys_act_as_over_skeletons(graph, clips, bound) -> None:  # type: ignore[no-untyped-def]
    player = make_mesh_player(graph, clips, bound, rng=0)
    assert player.mode == "mesh"
    assert player.press("p") and player.mode == "skeleton"
    assert not isinstance(player.update(1.0 / player.fps), MeshScene)
    assert player.press("p") and player.press("p") and player.mode == "mesh"
    assert player.press("1")  # request the first label ("walk")
    assert player.press("c") and player.playback.transition == "blend"
    player.close()


def test_play_writes_a_preview_of_the_meshes(graph_files: Path, meshes: Path,
                                             tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    out = tmp_path / "still.png"
    assert main(["play", str(graph_files), "--meshes", str(meshes), "--out", str(out),
                 "--frames", "30", "--size", "320x240", "--transition", "blend",
                 "--seed", "2"]) == 0
    assert "320x240, mesh, blend" in capsys.readouterr().out
    image = np.asarray(Image.open(out)).astype(int)
    skirt = np.array(SKIRT_COLOUR) * 255
    near = np.abs(image - skirt).max(axis=2) < 60  # lit and shaded, the skirt's red
    assert near.sum() > 50


def test_play_refuses_a_missing_mesh(graph_files: Path, meshes: Path, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    import shutil

    root = tmp_path / "m"
    shutil.copytree(meshes, root)
    (root / "test" / "frame_001050.ply").unlink()
    out = tmp_path / "p.png"
    assert main(["play", str(graph_files), "--meshes", str(root), "--out", str(out)]) == 2
    assert "take 'test': no mesh for take frames 1050" in capsys.readouterr().err
    assert not out.exists()
    assert main(["play", str(graph_files), "--mode", "mesh", "--out", str(out)]) == 2


@pytest.mark.window
@pytest.mark.skipif(not display_available(),
                    reason="needs a display; `make test` runs this under xvfb-run")
def test_the_window_plays_the_meshes(graph, clips, bound) -> None:  # type: ignore[no-untyped-def]
    from fvvgraph.player.window import run_window

    player = make_mesh_player(graph, clips, bound, rng=0, transition="blend")
    result = run_window(player, size=(320, 240), vsync=False, max_seconds=3.0)
    player.close()
    assert result.frames > 0 and result.reason == "timeout"
    assert player.playback.current.state.step > 0
