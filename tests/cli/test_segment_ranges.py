"""A labels.toml with ranges labels stretches of a real take; the labels, free strings, reach the
graph, the walk, the plan and every export."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest

from fvvgraph.cli import main
from fvvgraph.clip import load_clip, save_clip

LABELS = """\
[[ranges]]
take = "session"
start = 5.0
stop = 9.0
labels = ["wave hello", "greeting"]

[[ranges]]
take = "session"
start_frame = 600
stop_frame = 720
labels = ["look/around"]
"""


@pytest.fixture(scope="module")
def session(mocap_takes, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The first 40 s of the first real take, as one take file named ``session``."""
    from fvvgraph.io.mocap import read_bvh

    take = read_bvh(mocap_takes[0])
    folder = tmp_path_factory.mktemp("session")
    return save_clip(take.slice(0, 1200, name="session"), folder / "session.npz")


def test_ranges_label_a_long_take_through_to_the_exports(
        session: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    labels = tmp_path / "labels.toml"
    labels.write_text(LABELS)
    clips = tmp_path / "clips"
    assert main(["segment", str(session), "--label-file", str(labels), "--out", str(clips)]) == 0
    wave = load_clip(clips / "session_wave_hello_01.npz")
    look = load_clip(clips / "session_look_around_01.npz")
    assert (wave.take_start, wave.n_frames, wave.labels) == (150, 120, ("wave hello", "greeting"))
    assert (look.take_start, look.n_frames, look.labels) == (600, 120, ("look/around",))
    every = sorted(clips.glob("*.npz"))
    starts = sorted((load_clip(p).take_start, load_clip(p).n_frames) for p in every)
    assert sum(n for _, n in starts) == 1200  # the rules label the rest, with no gap
    assert all(a + n == b for (a, n), (b, _) in itertools.pairwise(starts))

    matches, graph = tmp_path / "matches.json", tmp_path / "graph.json"
    assert main(["detect", *map(str, every), "--out", str(matches)]) == 0
    assert main(["build", str(matches), "--out", str(graph), "--prune", "labels"]) == 0
    doc = json.loads(graph.read_text())
    carried = {label for node in doc["nodes"] for label in node["labels"]}
    assert {"wave hello", "greeting", "look/around"} <= carried

    walk = tmp_path / "walk.json"
    assert main(["walk", str(graph), "--to", "look/around", "wave hello", "--out",
                 str(walk)]) == 0
    steps = json.loads(walk.read_text())["steps"]
    assert any(s["clip"] == "session_wave_hello_01" for s in steps)

    plan = tmp_path / "plan"
    assert main(["plan", str(graph), "--labels", "wave hello", "look/around", "--min-label",
                 "1", "--response", "60", "--out", str(plan)]) == 0
    planned = json.loads((plan / "graph.json").read_text())
    assert {"wave hello", "look/around"} <= {x for n in planned["nodes"] for x in n["labels"]}

    usd = tmp_path / "usd"
    assert main(["export", "usd", str(graph), "--walk", str(walk), "--out", str(usd)]) == 0
    library = (usd / "library.usda").read_text()
    assert '"wave hello"' in library and '"look/around"' in library
    glb = tmp_path / "graph.glb"
    assert main(["export", "gltf", str(graph), "--out", str(glb)]) == 0
    import pygltflib

    extras = pygltflib.GLTF2().load(str(glb)).nodes[0].extras["fvvgraph"]["graph"]
    assert "wave hello" in {x for n in extras["nodes"] for x in n["labels"]}
    tres = tmp_path / "graph.tres"
    assert main(["export", "godot", str(graph), "--out", str(tres)]) == 0
    assert '"wave hello"' in tres.read_text() and '"look/around"' in tres.read_text()
    capsys.readouterr()


def test_ranges_only_cuts_the_ranges_alone(session: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    labels = tmp_path / "labels.toml"
    labels.write_text(LABELS)
    out = tmp_path / "clips"
    assert main(["segment", str(session), "--label-file", str(labels), "--ranges-only",
                 "--out", str(out)]) == 0
    assert sorted(p.stem for p in out.glob("*.npz")) == ["session_look_around_01",
                                                         "session_wave_hello_01"]
    assert "2 clips (1 wave hello, 1 look/around)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('[[ranges]]\ntake = "other"\nstart = 1\nlabels = ["x"]\n',
         r"name take\(s\) \['other'\] not given"),
        ('[[ranges]]\ntake = "session"\nstart = 30\nstop = 50\nlabels = ["x"]\n',
         r"\[\[ranges\]\] 1: \[30.0, 50.0\)s leaves take 'session' \(1200 frames, 40 s at "
         r"30 fps\)"),
        ('[[ranges]]\ntake = "session"\nstart = 1\nstop = 3\nlabels = ["x"]\n'
         '[[ranges]]\ntake = "session"\nstart_frame = 60\nstop_frame = 120\nlabels = ["y"]\n',
         r"\[\[ranges\]\] 2: frames \[60, …\) overlap \[\[ranges\]\] 1 \[30, 90\)"),
    ],
    ids=["unknown-take", "past-the-end", "overlap-across-units"],
)
def test_bad_ranges_exit_2_and_write_nothing(session: Path, tmp_path: Path, text: str,
                                             expected: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    import re

    labels = tmp_path / "labels.toml"
    labels.write_text(text)
    out = tmp_path / "clips"
    assert main(["segment", str(session), "--label-file", str(labels), "--out", str(out)]) == 2
    assert re.search(expected, capsys.readouterr().err)
    assert not out.exists()
