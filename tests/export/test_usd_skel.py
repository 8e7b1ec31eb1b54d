"""UsdSkel export of single clips: validation, metadata, exact round trip, atomic writes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdSkel

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.export._usd_common import gf_quats, validate_stage
from fvvgraph.export.rig import make_rig
from fvvgraph.export.usd_skel import read_usd_joints, write_clip_usd
from fvvgraph.skeleton import BODY_25


def _body25_clip(rng: np.random.Generator) -> Clip:
    """A BODY_25 figure walking 12 m along +X, with noise and missing joints."""
    base = np.array([[0.0, 1.6, 0.1], [0.0, 1.45, 0.0], [-0.2, 1.45, 0.0], [-0.25, 1.15, 0.0],
                     [-0.27, 0.9, 0.05], [0.2, 1.45, 0.0], [0.25, 1.15, 0.0], [0.27, 0.9, 0.05],
                     [0.0, 0.95, 0.0], [-0.1, 0.95, 0.0], [-0.1, 0.5, 0.02], [-0.1, 0.08, 0.0],
                     [0.1, 0.95, 0.0], [0.1, 0.5, 0.02], [0.1, 0.08, 0.0], [-0.03, 1.65, 0.08],
                     [0.03, 1.65, 0.08], [-0.07, 1.63, 0.0], [0.07, 1.63, 0.0], [0.1, 0.02, 0.15],
                     [0.14, 0.02, 0.13], [0.1, 0.02, -0.05], [-0.1, 0.02, 0.15],
                     [-0.14, 0.02, 0.13], [-0.1, 0.02, -0.05]])
    frames = 90
    pos = base[None] + rng.normal(scale=0.01, size=(frames, 25, 3))
    pos[:, :, 0] += np.linspace(0.0, 12.0, frames)[:, None]
    pos[rng.random((frames, 25)) < 0.05] = np.nan
    return Clip(pos, np.ones((frames, 25)), 30.0, "walk_body25", BODY_25)


@pytest.fixture(params=["bvh", "triangulated", "body25"])
def clip(request: pytest.FixtureRequest, take: Clip, triangulated: Clip,
         rng: np.random.Generator) -> Clip:
    if request.param == "bvh":
        return take.slice(3000, 3240, name="walk_bvh")
    if request.param == "triangulated":
        return triangulated
    return _body25_clip(rng)


@pytest.mark.parametrize("display", [False, True], ids=["plain", "display"])
def test_clip_stage_validates_and_round_trips(clip: Clip, display: bool, tmp_path: Path) -> None:
    path = write_clip_usd(tmp_path / "clip.usda", clip, display=display)
    assert validate_stage(path) == []
    got, joints = read_usd_joints(path)
    rig = make_rig(clip)
    expected = rig.to_export(clip.positions)
    present = np.isfinite(expected[..., 0])
    assert got.shape == expected.shape
    assert joints == rig.joint_paths
    assert np.abs(got - expected)[present].max() < 1e-5
    stage = Usd.Stage.Open(str(path))
    assert stage.HasAuthoredMetadata("upAxis") and UsdGeom.GetStageUpAxis(stage) == "Y"
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == stage.GetFramesPerSecond() == clip.fps
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, clip.n_frames - 1)
    assert stage.GetDefaultPrim().GetPath() == "/Character"
    data = stage.GetRootLayer().customLayerData
    assert (data["format"], data["version"], data["clip"]) == ("fvvgraph.usd", 1, clip.name)
    assert bool(stage.GetPrimAtPath("/Character/Display/Bones")) == display


def test_every_channel_is_sampled_at_every_frame(take: Clip, tmp_path: Path) -> None:
    clip = take.slice(100, 130)
    stage = Usd.Stage.Open(str(write_clip_usd(tmp_path / "c.usdc", clip)))
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/Character/Anim"))
    counts = {a.GetName(): a.GetNumTimeSamples() for a in
              (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr())}
    assert set(counts.values()) == {clip.n_frames}
    frames = stage.GetPrimAtPath("/Character/Anim").GetAttribute("fvvgraph:sourceFrame")
    assert [frames.Get(t) for t in range(clip.n_frames)] == list(range(clip.n_frames))
    mesh = stage.GetPrimAtPath("/Character/Proxy")
    binding = UsdSkel.BindingAPI(mesh)
    assert binding.GetSkeletonRel().GetTargets() == ["/Character/Skeleton"]
    assert binding.GetJointIndicesPrimvar().GetElementSize() == 1
    assert set(binding.GetJointWeightsPrimvar().Get()) == {1.0}


def test_quaternions_meet_usd_as_w_x_y_z() -> None:
    q = gf_quats(np.array([[0.1, 0.2, 0.3, 0.927362]]))
    assert q[0].GetReal() == pytest.approx(0.927362)
    assert tuple(q[0].GetImaginary()) == pytest.approx((0.1, 0.2, 0.3))


def test_unwritable_output_is_an_input_error_and_writes_nothing(take: Clip, tmp_path: Path) -> None:
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("a file where the output folder should be")
    with pytest.raises(InputError, match="not_a_folder"):
        write_clip_usd(blocker / "clip.usda", take.slice(0, 5))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["not_a_folder"]


def test_a_failing_export_leaves_the_previous_file(take: Clip, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "clip.usda"
    write_clip_usd(path, take.slice(0, 5))
    before = path.read_bytes()
    from pxr import Sdf

    monkeypatch.setattr(Sdf.Layer, "Export", lambda self, p: False)
    with pytest.raises(InputError, match="could not write"):
        write_clip_usd(path, take.slice(0, 9))
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.usda"]


def test_wrong_suffix_is_refused(take: Clip, tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"expected a \.usda, \.usdc or \.usd file, got '\.abc'"):
        write_clip_usd(tmp_path / "clip.abc", take.slice(0, 5))
