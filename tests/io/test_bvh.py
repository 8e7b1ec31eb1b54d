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
                                              ("inch", 0.0254)], ids=["m", "cm", "mm", "inch"])
def test_explicit_units(tiny: Path, units: str, scale: float) -> None:
    clip = read_bvh(tiny, units=units, include_end_sites=True)
    assert_allclose(clip.positions, TINY_EXPECTED * scale, atol=1e-12)


@pytest.mark.parametrize(("factor", "expected"), [(1.0, "m"), (100.0, "cm"), (1000.0, "mm")],
                         ids=["metres", "centimetres", "millimetres"])
def test_auto_units_from_skeleton_size(tmp_path: Path, factor: float, expected: str,
                                       caplog) -> None:
    # a 1.7 m stick figure written in each unit
    text = (f"HIERARCHY\nROOT a\n{{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
            f"JOINT b\n{{\nOFFSET 0 {1.7 * factor} 0\nCHANNELS 1 Xrotation\nEnd Site\n{{\n"
            f"OFFSET 0 0.1 0\n}}\n}}\n}}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0 0 0\n")
    path = tmp_path / "stick.bvh"
    path.write_text(text)
    with caplog.at_level(logging.INFO, logger="fvvgraph.io.bvh"):
        clip = read_bvh(path)
    assert f"units guessed as {expected}" in caplog.text
    assert_allclose(clip.positions[0, 1, 1], 1.7)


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
        (lambda ls: ls.__setitem__(ls.index("Frames: 3"), "Frames: 4"),
         "tiny.bvh: 'Frames' says 4 but the MOTION section has 3 frame lines"),
        (lambda ls: ls.__setitem__(ls.index("Frames: 3"), "Frames: 0"),
         "tiny.bvh: 'Frames' is 0: the clip has no frames"),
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
         "tiny.bvh: line 28: channel values must be numbers"),
    ],
    ids=["channel-count", "frames-more", "zero-frames", "frame-time", "frames-header",
         "bad-channel", "unclosed", "not-bvh", "not-a-number"],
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
    with pytest.raises(InputError, match=r"empty.bvh: 'Frames' is 0: the clip has no frames"):
        read_bvh(path)


def test_unknown_units_lists_valid_ones(tiny: Path) -> None:
    with pytest.raises(InputError, match=r"'units' must be one of \['auto', 'm', 'cm', 'mm', "
                       r"'inch'\], got 'feet'"):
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
    assert read_bvh(path).fps == pytest.approx(fps, rel=1e-12)


def _numpy_read(path: Path) -> np.ndarray:
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(bvh, "_compiled_kernel", lambda name: None)
        return read_bvh(path, include_end_sites=True).positions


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
        assert _same_bits(read_bvh(path, include_end_sites=True).positions, _numpy_read(path))
    assert calls == [("motion_values", 0), ("forward_kinematics", None)] * 30
    # Signs, bare points, negative zero, Windows and old Mac line ends, blank lines take the
    # fast path: same values.
    for k, text in enumerate((TINY.replace("1 2 3 90", "+1 .5 3. -0.000"),
                              TINY.replace("\n", "\r\n"), TINY.replace("\n", "\r"),
                              TINY.replace("\n1 2 3 90", "\n\n  \t\n1 2 3 90") + "\n\n")):
        path = tmp_path / f"plain{k}.bvh"
        path.write_bytes(text.encode())
        calls.clear()
        assert _same_bits(read_bvh(path, include_end_sites=True).positions, _numpy_read(path))
        assert calls == [("motion_values", 0), ("forward_kinematics", None)], k
    # Numbers the fast path leaves to numpy's parser (an exponent, 16 digits): same values.
    for edit in ("1e0 2 3 90", "1 2.000000000000001 3 90", "+1 2 3 -.5e1"):
        path = tmp_path / "general.bvh"
        path.write_text(TINY.replace("1 2 3 90", edit))
        calls.clear()
        assert _same_bits(read_bvh(path, include_end_sites=True).positions, _numpy_read(path))
        assert calls == [("motion_values", 1), ("forward_kinematics", None)]


@pytest.mark.network
@pytest.mark.parametrize("reader", ["C"], indirect=True)
def test_the_compiled_reader_reads_the_real_takes_bit_for_bit(reader: str,
                                                              mocap_takes: list[Path]) -> None:
    for path in mocap_takes:
        assert _same_bits(read_bvh(path, include_end_sites=True).positions, _numpy_read(path))
