"""``fvvgraph build / walk / quality / budget`` end to end, with their exit statuses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvvgraph._io import write_json
from fvvgraph.cli import main
from fvvgraph.clip import Clip, save_clip
from fvvgraph.skeleton import SkeletonLayout

LAYOUT = SkeletonLayout("stick", ("Hips", "Head"), (-1, 0))


@pytest.fixture
def matches_file(tmp_path: Path) -> Path:
    names = [("stand_01", ["stand"]), ("walk_01", ["walk"]), ("stop_01", ["stop"])]
    entries = []
    for name, labels in names:
        pos = np.zeros((60, 2, 3))
        pos[:, :, 2] = np.linspace(0, 1, 60)[:, None]
        pos[:, 1, 1] = 0.8
        save_clip(Clip(pos, np.ones((60, 2)), 30.0, name, LAYOUT, labels=tuple(labels)),
                  tmp_path / "clips" / f"{name}.npz")
        entries.append({"name": name, "path": f"clips/{name}.npz", "frames": 60, "fps": 30.0,
                        "joints": 2, "layout": "stick", "labels": labels})
    doc = {"format": "fvvgraph.matches", "version": 1, "generator": "test",
           "parameters": {"preset": "test"}, "units": {}, "clips": entries, "pairs": [],
           # stand 40 ~ walk 10, walk 50 ~ stop 20, stand 10 ~ stop 50, walk 10 ~ walk 40
           "matches": {"a": [0, 1, 0, 1], "i": [40, 50, 10, 10], "b": [1, 2, 2, 1],
                       "j": [10, 20, 50, 40], "score": [0.2, 0.3, 0.1, 0.2], "yaw": [0.0] * 4,
                       # the floor shift laying b[j] on a[i] (the clips walk along +z)
                       "offset_x": [0.0] * 4,
                       "offset_z": [(i - j) / 59 for i, j in ((40, 10), (50, 20), (10, 50),
                                                              (10, 40))]}}
    return write_json(tmp_path / "matches.json", doc)


def test_build_walk_quality_budget(matches_file: Path, tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    graph = tmp_path / "graph.json"
    assert main(["build", str(matches_file), "--out", str(graph),
                 "--picture", str(tmp_path / "graph.png")]) == 0
    out = capsys.readouterr().out
    assert "pruning (largest): kept" in out and (tmp_path / "graph.png").stat().st_size > 1000
    doc = json.loads(graph.read_text())
    assert doc["format"] == "fvvgraph.graph" and doc["clips"][0]["path"] == "clips/stand_01.npz"

    walk = tmp_path / "walk.json"
    assert main(["walk", str(graph), "--to", "stand", "walk", "stop", "--out", str(walk)]) == 0
    assert "goal walk" in capsys.readouterr().out
    assert main(["walk", str(graph), "--random", "300", "--seed", "4", "--out",
                 str(tmp_path / "r1.json")]) == 0
    assert main(["walk", str(graph), "--random", "300", "--seed", "4", "--out",
                 str(tmp_path / "r2.json")]) == 0
    assert (tmp_path / "r1.json").read_bytes() == (tmp_path / "r2.json").read_bytes()
    capsys.readouterr()

    assert main(["quality", str(graph), "--require", "kept>=0.3", "--require",
                 "reachable=stand,walk,stop", "--require", "response[walk]<=200",
                 "--json", str(tmp_path / "q.json")]) == 0
    assert "all 3 requirement(s) hold" in capsys.readouterr().out
    assert json.loads((tmp_path / "q.json").read_text())["failures"] == []
    assert main(["quality", str(graph), "--require", "kept>=0.99"]) == 3
    err = capsys.readouterr().err
    assert "1 of 1 requirement(s) failed" in err and "kept>=0.99: kept is" in err
    assert main(["quality", str(graph), "--require", "kept>>1"]) == 2
    assert "requirement 'kept>>1'" in capsys.readouterr().err
    # the figures at the cut, measured on the clips the graph names, gate like any other
    assert main(["quality", str(graph), "--require", "jump[max]<=30", "--require",
                 "min_node>=9", "--require", "velocity_jump[p95]<=0.5", "--json",
                 str(tmp_path / "q2.json")]) == 0
    out = capsys.readouterr().out
    assert "at the cut (measured on the clips" in out and "all 3 requirement(s) hold" in out
    figures = json.loads((tmp_path / "q2.json").read_text())["figures"]
    assert figures["cuts"]["jump_mm"]["max"] <= 30
    assert len(figures["per_transition"]["jump_mm"]) == figures["transitions"]
    assert main(["quality", str(graph), "--require", "jump[median]>=1"]) == 3  # they are 0
    assert "jump[median]>=1: jump[median] is" in capsys.readouterr().err
    assert main(["quality", str(graph), "--no-clips", "--require", "jump[max]<=30"]) == 2
    assert "measured on the clips" in capsys.readouterr().err
    assert main(["quality", str(graph), "--require", "sliding[median]<=2"]) == 2
    assert "no foot joints" in capsys.readouterr().err  # the stick figure has no feet

    assert main(["budget", str(graph), "--walk", str(walk), "--json",
                 str(tmp_path / "b.json")]) == 0
    out = capsys.readouterr().out
    assert "reconstruct" in out and "cheaper" in out
    budget = json.loads((tmp_path / "b.json").read_text())
    assert budget["format"] == "fvvgraph.budget" and budget["used_frames"] > 0


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d.update(version=7), "'version': this fvvgraph reads version 1"),
    (lambda d: d["matches"]["a"].__setitem__(0, 5), "matches.matches.a"),
    (lambda d: d["matches"]["i"].__setitem__(0, 99),
     "'matches.i'[0]: frame 99 is outside clip 'stand_01'"),
], ids=["unknown-version", "missing-clip", "frame-out-of-range"])
def test_build_bad_matches_exit_2(matches_file: Path, tmp_path: Path, change,
                                  message: str, capsys: pytest.CaptureFixture[str]) -> None:
    doc = json.loads(matches_file.read_text())
    change(doc)
    matches_file.write_text(json.dumps(doc))
    out = tmp_path / "graph.json"
    assert main(["build", str(matches_file), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_walk_to_unknown_label_exit_2(matches_file: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    graph = tmp_path / "graph.json"
    assert main(["build", str(matches_file), "--out", str(graph)]) == 0
    capsys.readouterr()
    assert main(["walk", str(graph), "--to", "run", "--out", str(tmp_path / "w.json")]) == 2
    err = capsys.readouterr().err
    assert "label 'run'" in err and "['stand', 'stop', 'walk']" in err
    labels = tmp_path / "labels.toml"
    labels.write_text('[clips]\nrun_01 = ["run"]\n')
    assert main(["build", str(matches_file), "--out", str(graph), "--labels", str(labels)]) == 2
    assert "run_01" in capsys.readouterr().err


def test_segment_cuts_a_take_into_labelled_clips(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    # stand 2 s, walk 4 s at 1 m/s (accelerating and slowing over 0.5 s), stand 2 s
    t = np.arange(240) / 30.0
    speed = np.interp(t, [0, 2, 2.5, 5.5, 6, 8], [0, 0, 1, 1, 0, 0])
    z = np.cumsum(speed) / 30.0
    pos = np.zeros((240, 2, 3))
    pos[:, :, 2] = z[:, None]
    pos[:, 0, 1], pos[:, 1, 1] = 0.9, 1.6
    take = tmp_path / "take.npz"
    save_clip(Clip(pos, np.ones((240, 2)), 30.0, "take", LAYOUT), take)
    out = tmp_path / "clips"
    assert main(["segment", str(take), "--out", str(out)]) == 0
    names = sorted(p.stem for p in out.glob("*.npz"))
    assert names[0].startswith("take_") and {n.split("_")[1] for n in names} >= {"stand", "walk"}
    assert "take: 240 frames ->" in capsys.readouterr().out
    assert main(["segment", str(take), "--out", str(tmp_path / "w"), "--labels", "walk"]) == 0
    assert {p.stem.split("_")[1] for p in (tmp_path / "w").glob("*.npz")} == {"walk"}
    assert main(["segment", str(take), "--out", str(tmp_path / "x"), "--labels", "dance"]) == 2
    assert "no clip can have label 'dance'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
