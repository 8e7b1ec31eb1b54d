"""TRC reader and writer (Pose2Sim's file, round trips, units) and the one clip-file loader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.clip import Clip, save_clip
from fvvgraph.errors import InputError
from fvvgraph.io.mocap import read_clip_file, read_trc, write_trc
from fvvgraph.skeleton import BODY_25, COCO_17, SkeletonLayout

POSE2SIM_MARKERS = (
    "RHip", "RKnee", "RAnkle", "RBigToe", "RSmallToe", "RHeel", "LHip", "LKnee", "LAnkle",
    "LBigToe", "LSmallToe", "LHeel", "Neck", "Head", "Nose", "RShoulder", "RElbow", "RWrist",
    "LShoulder", "LElbow", "LWrist",
)


def _clip(rng: np.random.Generator, layout: SkeletonLayout = COCO_17, frames: int = 4,
          fps: float = 60.0) -> Clip:
    pos = rng.normal(size=(frames, layout.n_joints, 3))
    pos[1, 2] = np.nan
    return Clip(pos, np.ones(pos.shape[:2]), fps, "take_1", layout)


def test_pose2sim_trc(pose2sim_demo: Path) -> None:
    clip = read_trc(pose2sim_demo / "opensim" / "Balancing_for_IK.trc")
    assert clip.n_frames == 100 and clip.fps == 60.0
    assert clip.layout.joints == POSE2SIM_MARKERS
    assert clip.layout.parents == (-1,) * 21
    assert_allclose(clip.positions[0, 0], [-0.06499776880731584, 0.9015132201416929,
                                           -1.4005735926016618])
    # metres, Y up: the head is ~1.5-1.8 m above the big toes
    height = clip.positions[:, clip.layout.index("Head"), 1] - clip.positions[:, 3, 1]
    assert 1.4 < np.median(height) < 1.9
    assert (clip.confidence == 1).all()


@pytest.mark.parametrize("units", ["m", "cm", "mm"], ids=["m", "cm", "mm"])
def test_round_trip(tmp_path: Path, rng: np.random.Generator, units: str) -> None:
    clip = _clip(rng)
    path = write_trc(tmp_path / "take_1.trc", clip, units=units)
    back = read_trc(path)
    assert back.layout is COCO_17  # marker names are exactly a built-in layout's
    assert back.fps == clip.fps and back.name == "take_1"
    assert_array_equal(np.isnan(back.positions), np.isnan(clip.positions))
    assert_allclose(back.positions, clip.positions, rtol=1e-12, atol=1e-15, equal_nan=True)
    assert back.confidence[1, 2] == 0 and back.confidence.sum() == clip.n_frames * 17 - 1
    lines = path.read_text().splitlines()
    assert lines[0] == "PathFileType\t4\t(X/Y/Z)\ttake_1.trc"
    assert lines[2].split("\t")[4] == units
    assert lines[3].startswith("Frame#\tTime\tNose\t\t\tLEye\t\t\t")
    assert lines[4].startswith("\t\tX1\tY1\tZ1\tX2")


@settings(max_examples=25, deadline=None)
@given(positions=arrays(np.float64, st.tuples(st.integers(1, 5), st.integers(1, 4),
                                              st.just(3)),
                        elements=st.floats(-1e4, 1e4, allow_nan=False)),
       fps=st.sampled_from([24.0, 29.97, 30.0, 59.94, 100.0]))
def test_round_trip_in_metres_is_exact(tmp_path_factory, positions: np.ndarray,
                                       fps: float) -> None:
    J = positions.shape[1]
    layout = SkeletonLayout("markers", tuple(f"m{j}" for j in range(J)), (-1,) * J)
    clip = Clip(positions, np.ones(positions.shape[:2]), fps, "c", layout)
    back = read_trc(write_trc(tmp_path_factory.mktemp("trc") / "c.trc", clip))
    assert_array_equal(back.positions, clip.positions)
    assert back.fps == fps and back.layout.joints == layout.joints


def test_layout_reorders_and_drops(tmp_path: Path, rng: np.random.Generator) -> None:
    clip = _clip(rng)
    path = write_trc(tmp_path / "c.trc", clip)
    sub = COCO_17.subset(["LHip", "RHip", "Nose"], name="three")
    back = read_trc(path, layout=sub)
    assert back.layout is sub
    order = [COCO_17.index(j) for j in sub.joints]
    assert_allclose(back.positions, clip.positions[:, order], equal_nan=True)
    with pytest.raises(InputError, match=r"c.trc: layout 'BODY_25' needs joints \['Neck'"):
        read_trc(path, layout="BODY_25")


def test_missing_markers_as_empty_fields(tmp_path: Path) -> None:
    text = ("PathFileType\t4\t(X/Y/Z)\tm.trc\n"
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\n"
            "100\t100\t2\t2\tmm\t100\n"
            "Frame#\tTime\tA\t\t\tB\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
            "1\t0\t1000\t2000\t3000\t\t\t\n"
            "2\t0.01\t1\t2\t3\n")
    path = tmp_path / "m.trc"
    path.write_text(text)
    clip = read_trc(path)
    assert_allclose(clip.positions[0, 0], [1, 2, 3])
    assert np.isnan(clip.positions[:, 1]).all() and (clip.confidence[:, 1] == 0).all()
    assert clip.fps == 100.0


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda ls: ls.__setitem__(0, "Hello"), r"x.trc: line 1: expected a TRC header"),
        (lambda ls: ls.__setitem__(2, ls[2].replace("\t17\t", "\t1e400\t")),
         r"x.trc: line 3: 'NumMarkers' must be a count of the marker names on line 4, got "
         r"'1e400'"),
        (lambda ls: ls.__setitem__(2, ls[2].replace("\t17\t", "\t-17\t")),
         r"x.trc: line 3: 'NumMarkers' must be a count"),
        (lambda ls: ls.__setitem__(5, "\t".join([*ls[5].split("\t")[:3], "-inf",
                                                 *ls[5].split("\t")[4:]])),
         r"x.trc: line 6: marker values must be finite numbers or empty"),
        (lambda ls: ls.__setitem__(2, ls[2].replace("60\t60", "fast\t60", 1)),
         r"x.trc: line 3: 'DataRate' and 'NumMarkers' must be numbers"),
        (lambda ls: ls.__setitem__(3, ls[3].replace("\tLWrist\t\t", "")),
         r"x.trc: line 4: 'NumMarkers' is 17 but 16 marker names"),
        (lambda ls: ls.__setitem__(6, ls[6] + "\t1.0"),
         r"x.trc: line 7: expected 53 values \(Frame#, Time and 3 x 17 markers\), got 54"),
        (lambda ls: ls.__setitem__(5, ls[5].replace("\t", "\tz", 3)),
         r"x.trc: line 6: marker values must be numbers"),
        (lambda ls: ls.__delitem__(slice(5, None)), r"x.trc: no data rows"),
    ],
    ids=["not-trc", "huge-count", "negative-count", "infinite", "rate", "names", "long-row",
         "not-number", "no-rows"],
)
def test_bad_trc(tmp_path: Path, rng: np.random.Generator, edit, expected: str) -> None:
    path = write_trc(tmp_path / "x.trc", _clip(rng))
    lines = path.read_text().splitlines()
    edit(lines)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=expected):
        read_trc(path)


# --------------------------------------------------------------------------- read_clip_file


def test_read_clip_file_dispatches(tmp_path: Path, rng: np.random.Generator) -> None:
    clip = _clip(rng, BODY_25)
    save_clip(clip, tmp_path / "a.npz")
    write_trc(tmp_path / "b.TRC", clip)
    from_npz = read_clip_file(tmp_path / "a.npz")
    from_trc = read_clip_file(tmp_path / "b.TRC", name="renamed")
    assert from_npz.name == "take_1" and from_trc.name == "renamed"
    assert from_npz.layout == BODY_25 and from_trc.layout is BODY_25
    assert_allclose(from_trc.positions, from_npz.positions, equal_nan=True)
    sub = read_clip_file(tmp_path / "a.npz", layout=BODY_25.subset(["LHip", "RHip"]))
    assert_allclose(sub.positions, clip.positions[:, [12, 9]])


def test_read_clip_file_bvh(tmp_path: Path) -> None:
    from tests.io.test_bvh import TINY  # the hand-worked file

    path = tmp_path / "tiny.bvh"
    path.write_text(TINY)
    clip = read_clip_file(path, name="t")
    assert clip.name == "t" and clip.layout.joints == ("Hips", "Chest", "Leg")
    assert clip.labels == ()


@pytest.mark.parametrize("name", ["clip.csv", "clip"], ids=["csv", "no-suffix"])
def test_read_clip_file_unknown_suffix(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_text("x")
    with pytest.raises(InputError, match=r"unknown clip file type .*; expected one of "
                       r"\.npz, \.bvh, \.trc"):
        read_clip_file(path)


def _standing(rng: np.random.Generator) -> Clip:
    """A 1.75 m performer (COCO-17 markers from the ankles, y = 0, to the nose, y = 1.75)."""
    pos = rng.uniform(-0.2, 0.2, size=(5, COCO_17.n_joints, 3))
    pos[:, :, 1] = rng.uniform(0.2, 1.5, size=(5, COCO_17.n_joints))
    pos[:, COCO_17.index("Nose"), 1] = 1.75
    pos[:, COCO_17.index("LAnkle"), 1] = 0.0
    return Clip(pos, np.ones(pos.shape[:2]), 60.0, "take", COCO_17)


@pytest.mark.parametrize("units", ["m", "cm", "mm", "inch", "ft", "cmu"])
def test_the_header_s_units_are_read_and_recorded(tmp_path: Path, rng: np.random.Generator,
                                                  units: str) -> None:
    clip = _standing(rng)
    back = read_trc(write_trc(tmp_path / "take.trc", clip, units=units))
    assert_allclose(back.positions, clip.positions, rtol=1e-12, atol=1e-15)
    assert back.file_units == units
    assert back.units_note == f"stated by the file ({units}; standing height 1.75 m)"


def test_units_given_override_the_header_with_a_warning(tmp_path: Path, rng: np.random.Generator,
                                                        caplog: pytest.LogCaptureFixture) -> None:
    clip = _standing(rng)
    path = write_trc(tmp_path / "take.trc", clip, units="mm")
    back = read_trc(path, units="cm")
    assert_allclose(back.positions, clip.positions * 10, rtol=1e-12)
    assert back.file_units == "cm" and back.units_note == "given as cm (the file states mm)"
    assert f"{path}: units cm as asked, though the file states mm" in caplog.text


def test_a_header_unit_unknown_is_picked_by_height(tmp_path: Path, rng: np.random.Generator,
                                                   caplog: pytest.LogCaptureFixture) -> None:
    clip = _standing(rng)
    path = write_trc(tmp_path / "take.trc", clip, units="inch")
    lines = path.read_text().splitlines()
    lines[2] = lines[2].replace("\tinch\t", "\tzoll\t")
    path.write_text("\n".join(lines) + "\n")
    back = read_trc(path)
    assert back.file_units == "inch" and back.units_note.startswith("auto: standing height")
    assert_allclose(back.positions, clip.positions, rtol=1e-12)
    assert "'Units' 'zoll' is none of" in caplog.text
