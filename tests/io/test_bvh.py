"""BVH reader: forward kinematics against hand-worked answers and an independent implementation,
the real walking takes, units, and errors naming the file and line."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fvvgraph.errors import InputError
from fvvgraph.io import bvh
from fvvgraph.io.bvh import read_bvh, read_bvh_layout

TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
  JOINT Leg
  {
    OFFSET 5 0 0
    CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 0 -20 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.04
1 2 3 0 0 0  0 0 0  5 0 0 0 0 0
1 2 3 90 0 0  0 0 0  7 0 0 0 0 90
0 0 0 0 0 0  90 90 0  5 0 0 0 0 0
"""

# worked by hand (file units): Hips, Chest, Chest_End, Leg, Leg_End
TINY_EXPECTED = np.array([
    [[1, 2, 3], [1, 12, 3], [1, 17, 3], [6, 2, 3], [6, -18, 3]],
    # Hips turned 90° about Z: the chest points to -X; the leg's position channels (7, 0, 0)
    # replace its offset and turn to +Y; its own 90° adds up to 180°, so its end points up
    [[1, 2, 3], [-9, 2, 3], [-14, 2, 3], [1, 9, 3], [1, 29, 3]],
    # chest Z then X (declared order: Rz @ Rx) sends its end along +Z (Rx @ Rz would give -X)
    [[0, 0, 0], [0, 10, 0], [0, 10, 5], [5, 0, 0], [5, -20, 0]],
], dtype=float)


@pytest.fixture(params=["numpy", "C"], autouse=True)
def reader(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Every test once with the numpy reader and once with the C kernels (where the extension
    is in use), which must give the same bits and errors."""
    if request.param == "numpy":
        monkeypatch.setattr(bvh, "_compiled_kernel", lambda name: None)
    elif bvh._compiled_kernel("motion_values") is None:
        pytest.skip("the C extension is not in use here (numpy's kernels)")
    return str(request.param)


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.bvh"
    path.write_text(TINY)
    return path


def test_tiny_known_answer(tiny: Path) -> None:
    clip = read_bvh(tiny, units="cm", include_end_sites=True)
    assert clip.layout.joints == ("Hips", "Chest", "Chest_End", "Leg", "Leg_End")
    assert clip.layout.parents == (-1, 0, 1, 0, 3)
    assert clip.fps == 25.0 and clip.name == "tiny" and clip.source == str(tiny)
    assert_allclose(clip.positions, TINY_EXPECTED * 0.01, atol=1e-12)
    assert (clip.confidence == 1).all() and clip.labels == ()


def test_end_sites_left_out_by_default(tiny: Path) -> None:
    clip = read_bvh(tiny, units="m", name="x")
    assert clip.layout.joints == ("Hips", "Chest", "Leg") and clip.name == "x"
    assert_allclose(clip.positions, TINY_EXPECTED[:, [0, 1, 3]], atol=1e-12)
    assert read_bvh_layout(tiny) == clip.layout


@pytest.mark.parametrize(("units", "scale"), [("m", 1), ("cm", 0.01), ("mm", 0.001),
                                              ("inch", 0.0254), ("ft", 0.3048),
                                              ("cmu", 0.0254 / 0.45)],
                         ids=["m", "cm", "mm", "inch", "ft", "cmu"])
def test_explicit_units(tiny: Path, units: str, scale: float) -> None:
    clip = read_bvh(tiny, units=units, include_end_sites=True)
    assert_allclose(clip.positions, TINY_EXPECTED * scale, atol=1e-12)
    assert clip.file_units == units and clip.units_note == f"given as {units}"


@pytest.mark.parametrize(("factor", "expected"),
                         [(1.0, "m"), (100.0, "cm"), (1000.0, "mm"), (1 / 0.0254, "inch"),
                          (1 / 0.3048, "ft"), (0.45 / 0.0254, "cmu")],
                         ids=["metres", "centimetres", "millimetres", "inches", "feet", "cmu"])
def test_auto_units_from_the_performer_s_height(tmp_path: Path, factor: float, expected: str,
                                                caplog) -> None:
    # a 1.7 m stick figure (head end included) written in each unit
    text = (f"HIERARCHY\nROOT a\n{{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
            f"JOINT b\n{{\nOFFSET 0 {1.6 * factor!r} 0\nCHANNELS 1 Xrotation\nEnd Site\n{{\n"
            f"OFFSET 0 {0.1 * factor!r} 0\n}}\n}}\n}}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n"
            "0 0 0 0\n")
    path = tmp_path / "stick.bvh"
    path.write_text(text)
    with caplog.at_level(logging.INFO, logger="fvvgraph.io.units"):
        clip = read_bvh(path)
    assert clip.file_units == expected
    said = [r.getMessage() for r in caplog.records if r.name == "fvvgraph.io.units"]
    assert len(said) == 1 and said[0].startswith(f"{path}: units auto: ")
    assert f"is 1.70 m in {expected}, the only unit" in said[0]
    assert clip.units_note in said[0]
    assert_allclose(clip.positions[0, 1, 1], 1.6)


def test_auto_units_refuses_a_performer_no_unit_makes_human(tmp_path: Path) -> None:
    # 0.5 file units tall: 0.5 m, 5 mm, 12.7 mm, 15 cm, 2.8 cm ... none is 1.2-2.2 m
    text = ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
            "End Site\n{\nOFFSET 0 0.5 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.04\n0 0 0\n")
    path = tmp_path / "doll.bvh"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_bvh(path)
    message = str(info.value)
    assert message.startswith(f"{path}: units: no unit makes the performer 1.2 to 2.2 m tall")
    for shown in ("m 0.5 m", "cm 0.005 m", "mm 0.0005 m", "inch 0.0127 m", "ft 0.152 m",
                  "cmu 0.0282 m", "--units"):
        assert shown in message


def _random_bvh(rng: np.random.Generator, n_joints: int, n_frames: int) -> tuple[str, list]:
    """A random chain-and-branch hierarchy with random channel orders and some position channels."""
    joints = []
    for j in range(n_joints):
        parent = -1 if j == 0 else int(rng.integers(0, j))
        rot = "".join(rng.permutation(list("XYZ"))[: int(rng.integers(0, 4))])
        pos = "XYZ" if j == 0 or rng.random() < 0.3 else ""
        channels = [f"{a}position" for a in pos] + [f"{a}rotation" for a in rot]
        rng.shuffle(channels)
        joints.append((parent, rng.normal(size=3), channels))
    children: dict[int, list[int]] = {}
    for j, (p, _, _) in enumerate(joints):
        children.setdefault(p, []).append(j)
    order: list[int] = []

    def emit(j: int, depth: int) -> list[str]:
        order.append(j)
        parent, offset, channels = joints[j]
        pad = "  " * depth
        head = "ROOT" if parent < 0 else "JOINT"
        numbers = " ".join(repr(float(v)) for v in offset)
        out = [f"{pad}{head} j{j}", f"{pad}{{", f"{pad}  OFFSET {numbers}"]
        if channels:
            out.append(f"{pad}  CHANNELS {len(channels)} {' '.join(channels)}")
        for c in children.get(j, []):
            out += emit(c, depth + 1)
        return [*out, f"{pad}}}"]

    lines = ["HIERARCHY", *emit(0, 0)]
    n_channels = sum(len(joints[j][2]) for j in order)
    values = rng.uniform(-180, 180, (n_frames, n_channels))
    lines += ["MOTION", f"Frames: {n_frames}", "Frame Time: 0.0333333"]
    lines += [" ".join(repr(float(v)) for v in row) for row in values]
    return "\n".join(lines) + "\n", [(joints[j], j) for j in order], values


def _reference_fk(spec: list, values: np.ndarray) -> np.ndarray:
    """Independent FK: one 4x4 matrix per joint per frame, scipy for the Euler angles."""
    F = values.shape[0]
    out = np.zeros((F, len(spec), 3))
    for f in range(F):
        world: dict[int, np.ndarray] = {}
        col = 0
        for k, ((parent, offset, channels), j) in enumerate(spec):
            local_t = np.array(offset, dtype=float)
            seq, angles = "", []
            for ch in channels:
                if ch.endswith("position"):
                    local_t["XYZ".index(ch[0])] = values[f, col]
                else:
                    seq += ch[0]
                    angles.append(values[f, col])
                col += 1
            M = np.eye(4)
            if seq:
                M[:3, :3] = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
            M[:3, 3] = local_t
            world[j] = M if parent < 0 else world[parent] @ M
            out[f, k] = world[j][:3, 3]
    return out


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_joints=st.integers(1, 7), n_frames=st.integers(1, 4))
def test_fk_matches_an_independent_implementation(tmp_path_factory: pytest.TempPathFactory,
                                                  seed: int, n_joints: int,
                                                  n_frames: int) -> None:
    rng = np.random.default_rng(seed)
    text, spec, values = _random_bvh(rng, n_joints, n_frames)
    path = tmp_path_factory.mktemp("bvh") / "random.bvh"
    path.write_text(text)
    clip = read_bvh(path, units="m")
    assert clip.layout.joints == tuple(f"j{j}" for _, j in spec)
    assert_allclose(clip.positions, _reference_fk(spec, values), atol=1e-9)


def test_real_walking_takes(mocap_takes: list[Path]) -> None:
    for path, frames in zip(mocap_takes, (7184, 3945), strict=True):
        clip = read_bvh(path)
        assert clip.n_frames == frames and clip.fps == 30.0 and clip.n_joints == 22
        assert clip.layout.joints[0] == "Hips" and "Head" in clip.layout.joints
        assert clip.layout == read_bvh_layout(path)
        # metres after unit conversion: a standing person's head is 1.4-1.9 m above the feet
        P = clip.positions
        height = P[:, clip.layout.index("Head"), 1] - P[:, :, 1].min(axis=1)
        assert 1.3 < np.median(height) < 1.9
        # rigid bones: every parent-child distance is the same in every frame
        bones = np.stack([np.linalg.norm(P[:, j] - P[:, p], axis=1)
                          for j, p in enumerate(clip.layout.parents) if p >= 0], axis=1)
        assert np.abs(bones - bones[0]).max() < 1e-9
        assert bones[0].min() > 0.01 or np.sort(bones[0])[1] > 0.01


def _motion_line(path: Path, lines: list[str], frame: int) -> int:
    return lines.index("MOTION") + 3 + frame


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda ls: ls.__setitem__(_motion_line(Path(), ls, 1), ls[_motion_line(Path(), ls, 1)]
                                   .rsplit(" ", 1)[0]),
         "tiny.bvh: line 29 (MOTION frame 2): expected 15 channel values as the hierarchy "
         "declares, got 14"),
        (lambda ls: ls.__setitem__(ls.index("Frames: 3"), "Frames: -3"),
         "tiny.bvh: line 26: 'Frames' must be a count >= 0, got -3"),
        (lambda ls: ls.__setitem__(ls.index("OFFSET 5 0 0".rjust(16)), "    OFFSET 5 nan 0"),
         "tiny.bvh: line 17: OFFSET needs 3 finite numbers, got ['5', 'nan', '0']"),
        (lambda ls: ls.__setitem__(ls.index("Frame Time: 0.04"), "Frame Time: 0"),
         "tiny.bvh: 'Frame Time' must be a positive number, got 0.0"),
        (lambda ls: ls.__setitem__(ls.index("Frames: 3"), "Frame 3"),
         "tiny.bvh: line 26: expected 'Frames: <number>' after MOTION"),
        (lambda ls: ls.__setitem__(8, "    CHANNELS 3 Zrotation Xrotation Wrotation"),
         "tiny.bvh: line 9: CHANNELS of 'Chest': expected 3 of"),
        (lambda ls: ls.__delitem__(23),
         "tiny.bvh: line 24: joint 'Hips' is not closed before MOTION"),
        (lambda ls: ls.__setitem__(0, "HIERARCHIE"),
         "tiny.bvh: line 1: expected 'HIERARCHY'"),
        (lambda ls: ls.__setitem__(_motion_line(Path(), ls, 0), "1 2 3 0 0 0 0 0 0 5 0 0 0 0 x"),
         "tiny.bvh: line 28: channel values must be finite numbers, got"),
        (lambda ls: ls.__setitem__(_motion_line(Path(), ls, 2), "0 0 0 0 0 0 90 inf 0 5 0 0 0 0 0"),
         "tiny.bvh: line 30: channel values must be finite numbers, got"),
    ],
    ids=["channel-count", "negative-frames", "nan-offset", "frame-time", "frames-header",
         "bad-channel", "unclosed", "not-bvh", "not-a-number", "infinite"],
)
def test_bad_bvh_names_file_and_line(tmp_path: Path, edit, expected: str) -> None:
    lines = TINY.splitlines()
    edit(lines)
    path = tmp_path / "tiny.bvh"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read_bvh(path, units="cm")
    assert str(info.value).startswith(f"{tmp_path}/{expected}")


def test_zero_frames_is_an_input_error_even_without_lines(tmp_path: Path) -> None:
    path = tmp_path / "empty.bvh"
    path.write_text(TINY.split("Frames:")[0] + "Frames: 0\nFrame Time: 0.04\n")
    with pytest.raises(InputError, match=r"empty.bvh: 'Frames' says 0 but the MOTION section "
                       r"has no frame lines; a clip needs at least one frame"):
        read_bvh(path)


def test_unknown_units_lists_valid_ones(tiny: Path) -> None:
    with pytest.raises(InputError, match=r"tiny.bvh: 'units': expected one of \['auto', 'm', "
                       r"'cm', 'mm', 'inch', 'ft', 'cmu'\], got 'feet'"):
        read_bvh(tiny, units="feet")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"nope\.bvh: file not found"):
        read_bvh(tmp_path / "nope.bvh")


@pytest.mark.parametrize(
    ("frame_time", "fps"),
    [("0.033333", 30.0), ("0.0333667", 30000 / 1001), ("0.04", 25.0), ("0.041667", 24.0),
     ("0.008333", 120.0), ("3.3333e-2", 1 / 3.3333e-2), ("0.0271", 1 / 0.0271)],
    ids=["30", "29.97", "25", "24", "120", "exponent-not-snapped", "uncommon-not-snapped"],
)
def test_frame_time_to_fps(tmp_path: Path, frame_time: str, fps: float) -> None:
    path = tmp_path / "t.bvh"
    path.write_text(TINY.replace("Frame Time: 0.04", f"Frame Time: {frame_time}"))
    assert read_bvh(path, units="cm").fps == pytest.approx(fps, rel=1e-12)


def _metres(path: Path) -> np.ndarray:
    return read_bvh(path, include_end_sites=True, units="m").positions


def _numpy_read(path: Path) -> np.ndarray:
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(bvh, "_compiled_kernel", lambda name: None)
        return read_bvh(path, include_end_sites=True, units="m").positions


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("reader", ["C"], indirect=True)
def test_the_compiled_reader_gives_the_numpy_reader_s_bits(reader: str, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[str, object]] = []
    kernel = bvh._compiled_kernel

    def counting(name: str) -> object:
        fn = kernel(name)

        def counted(*args: object) -> object:
            result = fn(*args)  # type: ignore[misc]
            calls.append((name, result))
            return result
        return counted

    monkeypatch.setattr(bvh, "_compiled_kernel", counting)
    rng = np.random.default_rng(7)
    for k in range(30):  # random skeletons and channel orders, numbers of 0 to 12 decimals
        # A few frames, or a few hundred.
        frames = int(rng.integers(1, 6)) if k % 3 else int(rng.integers(129, 400))
        text, _, _ = _random_bvh(rng, int(rng.integers(1, 8)), frames)
        head, motion = text.split("Frame Time: 0.0333333\n")
        rows = [" ".join(f"{float(v):.{int(rng.integers(0, 13))}f}" for v in line.split())
                for line in motion.splitlines()]
        path = tmp_path / f"random{k}.bvh"
        path.write_text(head + "Frame Time: 0.0333333\n" + "\n".join(rows) + "\n")
        assert _same_bits(_metres(path), _numpy_read(path))
    assert calls == [("motion_values", 0), ("forward_kinematics", None)] * 30
    # Signs, bare points, negative zero, Windows and old Mac line ends, blank lines take the
    # fast path: same values.
    for k, text in enumerate((TINY.replace("1 2 3 90", "+1 .5 3. -0.000"),
                              TINY.replace("\n", "\r\n"), TINY.replace("\n", "\r"),
                              TINY.replace("\n1 2 3 90", "\n\n  \t\n1 2 3 90") + "\n\n")):
        path = tmp_path / f"plain{k}.bvh"
        path.write_bytes(text.encode())
        calls.clear()
        assert _same_bits(_metres(path), _numpy_read(path))
        assert calls == [("motion_values", 0), ("forward_kinematics", None)], k
    # Numbers the fast path leaves to numpy's parser (an exponent, 16 digits): same values.
    for edit in ("1e0 2 3 90", "1 2.000000000000001 3 90", "+1 2 3 -.5e1"):
        path = tmp_path / "general.bvh"
        path.write_text(TINY.replace("1 2 3 90", edit))
        calls.clear()
        assert _same_bits(_metres(path), _numpy_read(path))
        assert calls == [("motion_values", 1), ("forward_kinematics", None)]


@pytest.mark.network
@pytest.mark.parametrize("reader", ["C"], indirect=True)
def test_the_compiled_reader_reads_the_real_takes_bit_for_bit(reader: str,
                                                              mocap_takes: list[Path]) -> None:
    for path in mocap_takes:
        assert _same_bits(_metres(path), _numpy_read(path))


def _frames_said(text: str, frames: int) -> str:
    return text.replace("Frames: 3", f"Frames: {frames}")


# What Blender 4.2's importer (bpy.ops.import_anim.bvh) was seen to read from each of these
# variants of one 3-frame file: every frame line, whatever 'Frames' says, blank lines skipped,
# any line end, tabs as spaces (tests/io/test_bvh_blender.py checks it against Blender).
LENIENT = {
    "frames-fewer-said": (lambda t: _frames_said(t, 2), True),
    "frames-more-said": (lambda t: _frames_said(t, 7), True),
    "frames-zero-said": (lambda t: _frames_said(t, 0), True),
    "crlf": (lambda t: t.replace("\n", "\r\n"), False),
    "cr": (lambda t: t.replace("\n", "\r"), False),
    "tabs": (lambda t: t.replace("  ", "\t").replace(" ", "\t"), False),
    "trailing-blank-lines": (lambda t: t + "\n\n   \n\t\n", False),
    "no-final-newline": (lambda t: t.rstrip("\n"), False),
    "blank-lines-between-frames": (lambda t: t.replace("0 0 0\n1 2 3", "0 0 0\n\n1 2 3"), False),
}


@pytest.mark.parametrize("variant", list(LENIENT), ids=list(LENIENT))
def test_read_as_blender_reads_it(tmp_path: Path, variant: str, caplog) -> None:
    edit, warned = LENIENT[variant]
    path = tmp_path / "take.bvh"
    path.write_bytes(edit(TINY).encode())
    with caplog.at_level(logging.WARNING, logger="fvvgraph.io.bvh"):
        clip = read_bvh(path, units="cm", include_end_sites=True)
    assert_allclose(clip.positions, TINY_EXPECTED * 0.01, atol=1e-12)
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    if warned:
        said = int(variant == "frames-fewer-said") * 2 + int(variant == "frames-more-said") * 7
        assert warnings == [f"{path}: 'Frames' says {said} but the MOTION section has 3 frame "
                            "lines; read all 3 (as Blender does)"]
    else:
        assert warnings == []


def test_frames_far_beyond_the_file_are_read_as_the_lines_say(tmp_path: Path, caplog) -> None:
    # a count no memory could hold (and more than C's integers): the lines decide
    path = tmp_path / "take.bvh"
    path.write_text(_frames_said(TINY, 10**30))
    with caplog.at_level(logging.WARNING, logger="fvvgraph.io.bvh"):
        clip = read_bvh(path, units="cm")
    assert clip.n_frames == 3 and "read all 3" in caplog.text
