"""The plan on the two real takes, as a user runs it: segment, detect, build, plan, then every
other command on the planned graph, each in a fresh process; the USD library opened in Blender."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.network, pytest.mark.slow]

LABELS = ["stand", "start", "walk", "turn", "stop"]
#: Blender's Python module (bpy 4.2) lives in a venv of its own (``make bpy`` makes
#: ``.bpy-venv``); FVVGRAPH_BPY_PYTHON names it (``make test`` sets it).
BPY_PYTHON = Path(os.environ.get("FVVGRAPH_BPY_PYTHON",
                                 Path(__file__).resolve().parents[2] / ".bpy-venv/bin/python"))


def _fvvgraph(*args: str | Path, code: int = 0) -> subprocess.CompletedProcess[str]:
    done = subprocess.run([sys.executable, "-m", "fvvgraph", *map(str, args)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == code, done.stderr + done.stdout
    return done


@pytest.fixture(scope="module")
def built(mocap_takes: list[Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The takes segmented, matched (default preset) and built twice: the default cut check
    (30 mm) and one keeping cuts up to the default preset's 40 mm threshold."""
    work = tmp_path_factory.mktemp("plan_real")
    _fvvgraph("segment", *mocap_takes[:2], "--out", work / "clips")
    _fvvgraph("detect", *sorted((work / "clips").glob("*.npz")), "--out", work / "matches.json")
    _fvvgraph("build", work / "matches.json", "--prune", "labels", "--out", work / "graph.json")
    _fvvgraph("build", work / "matches.json", "--prune", "labels", "--max-jump", "40",
              "--out", work / "graph40.json")
    return work


def test_default_graph_cannot_respond_in_3_s_and_says_how_fast_it_can(built: Path) -> None:
    out = built / "plan30"
    done = _fvvgraph("plan", built / "graph.json", "--labels", *LABELS, "--min-label", "2s",
                     "--response", "3s", "--out", out, code=2)
    assert "response:" in done.stderr and "--response" in done.stderr
    assert not out.exists()


@pytest.fixture(scope="module")
def planned(built: Path) -> Path:
    out = built / "plan"
    _fvvgraph("plan", built / "graph40.json", "--labels", *LABELS, "--min-label", "2s",
              "--response", "3s", "--max-jump", "40mm", "--out", out)
    return out


def test_plan_is_exact_and_under_a_tenth_of_the_frames(planned: Path) -> None:
    doc = json.loads((planned / "plan.json").read_text())
    assert doc["solver"]["status"] == "optimal" and doc["solver"]["gap"] == 0.0
    assert doc["frames"] <= 0.10 * doc["captured_frames"]
    assert doc["cost"]["saving_factor"] >= 10
    assert all(c["holds"] for c in doc["checks"])


def test_quality_verifies_every_constraint_in_a_fresh_process(planned: Path) -> None:
    doc = json.loads((planned / "plan.json").read_text())
    args: list[str | Path] = ["quality", planned / "graph.json", "--jump-limit", "40"]
    for r in doc["quality"]["requirements"]:
        args += ["--require", r]
    done = _fvvgraph(*args)
    assert f"all {len(doc['quality']['requirements'])} requirement(s) hold" in done.stdout


def test_other_commands_take_the_planned_graph(planned: Path, tmp_path: Path) -> None:
    _fvvgraph("walk", planned / "graph.json", "--to", *LABELS, "--out", tmp_path / "w.json")
    _fvvgraph("walk", planned / "graph.json", "--random", "900", "--seed", "1", "--out",
              tmp_path / "r.json")
    budget = _fvvgraph("budget", planned).stdout
    doc = json.loads((planned / "plan.json").read_text())
    assert f"reconstruct {doc['frames']} of {doc['captured_frames']}" in budget
    _fvvgraph("export", "godot", planned / "graph.json", "--out", tmp_path / "g.tres")
    assert (tmp_path / "g.tres").stat().st_size <= 1_000_000


@pytest.fixture(scope="module")
def planned_usd(planned: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("planned_usd") / "library"
    _fvvgraph("export", "usd", planned / "graph.json", "--out", out)
    return out


def test_planned_usd_library_is_small_and_validates(planned_usd: Path) -> None:
    from fvvgraph.export._usd_common import validate_stage

    files = [p for p in planned_usd.rglob("*") if p.is_file()]
    assert sum(p.stat().st_size for p in files) <= 10_000_000
    for layer in files:
        if layer.suffix in (".usda", ".usdc"):
            assert validate_stage(layer) == [], layer


_BLENDER_SCRIPT = """
import json, sys
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.usd_import(filepath=sys.argv[-2])
frame = int(sys.argv[-1])
arm = [o for o in bpy.data.objects if o.type == "ARMATURE"]
bpy.context.scene.frame_set(frame)
joints = {b.name: list(arm[0].matrix_world @ b.head) for b in arm[0].pose.bones} if arm else {}
print("RESULT" + json.dumps({"objects": len(bpy.data.objects), "armatures": len(arm),
                             "joints": joints}))
"""


@pytest.mark.blender
def test_planned_usd_library_opens_in_blender_with_the_clips_joints(
        planned_usd: Path, planned: Path, tmp_path: Path) -> None:
    import numpy as np
    from pxr import Usd

    from fvvgraph.graph.frames import read_clip
    from fvvgraph.graph.io import read_graph

    if not BPY_PYTHON.exists():  # a failure with the way out, never a silent skip
        pytest.fail(f"no Blender Python at {BPY_PYTHON}: run `make bpy` (or set "
                    "FVVGRAPH_BPY_PYTHON), or deselect with -m 'not blender'")
    script = tmp_path / "count.py"
    script.write_text(_BLENDER_SCRIPT)
    frame = 5
    done = subprocess.run([str(BPY_PYTHON), str(script), "--", str(planned_usd / "library.usda"),
                           str(frame)], capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    line = next(x for x in done.stdout.splitlines() if x.startswith("RESULT"))
    got = json.loads(line[len("RESULT"):])
    assert got["objects"] <= 5000 and got["armatures"] == 1
    # The library's Character shows its selected clip variant; Blender turns Y-up into Z-up.
    stage = Usd.Stage.Open(str(planned_usd / "library.usda"))
    clip_name = stage.GetPrimAtPath("/Library/Character").GetVariantSets() \
        .GetVariantSet("clip").GetVariantSelection()
    graph = read_graph(planned / "graph.json")
    name = next(c.name for c in graph.clips if c.name.replace("-", "_") == clip_name
                or c.name == clip_name)
    clip = read_clip(graph.clip(name).path, name)
    expected = clip.positions[frame]
    for k, joint in enumerate(clip.layout.joints):
        if joint not in got["joints"] or not np.all(np.isfinite(expected[k])):
            continue
        x, y, z = got["joints"][joint]
        np.testing.assert_allclose([x, z, -y], expected[k], atol=1e-4, err_msg=joint)
    assert len(got["joints"]) == len(clip.layout.joints)
