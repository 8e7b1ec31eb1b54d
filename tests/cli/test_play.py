"""``fvvgraph play``: offscreen previews, and clear messages instead of tracebacks."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "player"))

from _figures import read_video, tiny_graph

from fvvgraph.cli import main
from fvvgraph.graph.io import write_graph


@pytest.fixture
def graph_file(tmp_path: Path) -> Path:
    graph, _ = tiny_graph(folder=tmp_path / "clips")
    return write_graph(graph, tmp_path / "graph.json")


@pytest.mark.parametrize("mode", ["skeleton", "proxy"], ids=["skeleton", "proxy"])
def test_offscreen_mp4_of_a_goal_directed_walk(graph_file: Path, tmp_path: Path, mode: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "preview.mp4"
    status = main(["play", str(graph_file), "--offscreen", "--frames", "20", "--out", str(out),
                   "--size", "128x96", "--mode", mode, "--transition", "blend", "--to", "cheer",
                   "walk", "--seed", "3"])
    assert status == 0
    assert f"wrote {out} (20 frames at 30 fps, 128x96, {mode}, blend)" in capsys.readouterr().out
    assert read_video(out)[:2] == (20, (128, 96))


def test_png_previews_are_the_same_every_run(graph_file: Path, tmp_path: Path) -> None:
    from PIL import Image

    stills = []
    for k in range(2):
        out = tmp_path / f"still{k}.png"
        assert main(["play", str(graph_file), "--out", str(out), "--frames", "30",
                     "--size", "96x64", "--seed", "9"]) == 0
        stills.append(np.asarray(Image.open(out)))
    assert np.array_equal(stills[0], stills[1])


def test_no_display_suggests_offscreen(graph_file: Path, monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["play", str(graph_file)]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "--offscreen --frames N --out preview.mp4" in err
    assert "Traceback" not in err


def test_a_missing_gl_driver_is_a_message(graph_file: Path, tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    import moderngl

    def no_driver(**kwargs: object) -> None:
        raise Exception("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(moderngl, "create_standalone_context", no_driver)
    out = tmp_path / "p.mp4"
    assert main(["play", str(graph_file), "--out", str(out), "--frames", "2"]) == 2
    err = capsys.readouterr().err
    assert "cannot create an OpenGL 3.3 context with EGL" in err and "libegl1" in err
    assert "Traceback" not in err and not out.exists()


def test_a_graph_with_nothing_to_play_is_a_message(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from fvvgraph.graph.build import build_graph_arrays

    graph, _ = tiny_graph(folder=tmp_path / "clips")
    # the same clips with no match points: two dead-end chains, unpruned
    bare = build_graph_arrays(graph.clips, [], [], [], [], [], [], [], [])
    path = write_graph(bare, tmp_path / "bare.json")
    assert main(["play", str(path), "--out", str(tmp_path / "p.png"), "--frames", "2"]) == 2
    err = capsys.readouterr().err
    assert "no playable component" in err and "Traceback" not in err


@pytest.mark.parametrize(("argv", "message"), [
    (["--offscreen"], "--offscreen needs --out"),
    (["--out", "p.gif"], "'.mp4', '.png'"),
    (["--out", "p.mp4", "--to", "dance"], "label 'dance'"),
    (["--out", "p.mp4", "--frames", "0"], "--frames must be a positive integer"),
], ids=["no-out", "suffix", "label", "frames"])
def test_bad_arguments_exit_2(graph_file: Path, tmp_path: Path, argv: list[str], message: str,
                              capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["play", str(graph_file), *argv]) == 2
    assert message in capsys.readouterr().err


def test_bad_size_lists_the_form(graph_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["play", str(graph_file), "--size", "big"])
    assert exc.value.code == 2
    assert "expected WIDTHxHEIGHT" in capsys.readouterr().err
