"""DeepMimic motion files: forward kinematics, the humanoid's offsets, timing and bad input."""

from __future__ import annotations

import json
import logging
import re
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.errors import InputError
from fvvgraph.io.deepmimic import DEEPMIMIC_LAYOUT, DEEPMIMIC_OFFSETS, ROW_LENGTH, read_deepmimic
from fvvgraph.io.mocap import read_clip_file

REST = [1.0, 0.0, 0.0, 0.0]


def _row(duration: float = 1 / 30, root=(0.0, 0.9, 0.0), root_q=REST, knee: float = 0.0,
         right_hip=REST) -> list[float]:
    """A frame row: every ball joint at rest but the right hip, both knees at ``knee``."""
    row = [duration, *root, *root_q]
    row += REST + REST + list(right_hip) + [knee] + REST + REST + [0.0]  # chest .. right elbow
    row += [*REST, knee, *REST, *REST, 0.0]  # left hip .. left elbow
    return row


def _write(path: Path, rows: list[list[float]]) -> Path:
    path.write_text(json.dumps({"Loop": "none", "Frames": rows}))
    return path


def _at(clip, joint: str) -> np.ndarray:
    return clip.positions[:, DEEPMIMIC_LAYOUT.index(joint)]


def test_rest_pose_stacks_the_offsets(tmp_path: Path) -> None:
    clip = read_clip_file(_write(tmp_path / "rest.txt", [_row(), _row(0.0)]))
    assert (clip.fps, clip.n_frames, clip.layout) == (30.0, 2, DEEPMIMIC_LAYOUT)
    np.testing.assert_allclose(_at(clip, "neck")[0], [0, 0.9 + 0.236151 + 0.223894, 0])
    np.testing.assert_allclose(_at(clip, "right_ankle")[0],
                               [0, 0.9 - 0.421546 - 0.40987, 0.084887])
    np.testing.assert_allclose(_at(clip, "left_wrist")[0],
                               [-0.02405, 0.9 + 0.236151 + 0.2435 - 0.274788 - 0.258947, -0.18311])


def test_knees_bend_the_shins_back_and_the_root_turns_everything(tmp_path: Path) -> None:
    half = np.sqrt(0.5)
    rows = [_row(knee=-np.pi / 2), _row(root_q=[half, 0.0, half, 0.0])]  # yaw +90° about Y
    clip = read_deepmimic(_write(tmp_path / "bend.txt", rows))
    knee, ankle = _at(clip, "left_knee")[0], _at(clip, "left_ankle")[0]
    np.testing.assert_allclose(ankle - knee, [-0.40987, 0, 0], atol=1e-12)  # faces +X
    # turned +90° about Y: the right hip (+Z at rest) goes to +X
    np.testing.assert_allclose(_at(clip, "right_hip")[1] - _at(clip, "root")[1],
                               [0.084887, 0, 0], atol=1e-12)


def test_a_long_frame_is_filled_in_with_a_warning(tmp_path: Path,
                                                  caplog: pytest.LogCaptureFixture) -> None:
    rows = [_row(root=(0.0, 0.9, 0.0)), _row(2 / 30 * 0.98, root=(0.1, 0.9, 0.0)),
            _row(0.0, root=(0.3, 0.9, 0.0))]
    with caplog.at_level(logging.WARNING):
        clip = read_deepmimic(_write(tmp_path / "gap.txt", rows))
    assert "gap.txt: 1 frame(s) missing" in caplog.text
    np.testing.assert_allclose(_at(clip, "root")[:, 0], [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(clip.confidence[:, 0], [1, 1, 0, 1])


@pytest.mark.parametrize(
    ("document", "expected"),
    [
        ({"frames": []}, r"expected a DeepMimic motion: a JSON object with 'Frames'"),
        ({"Frames": []}, r"'Frames': must be a non-empty list"),
        ({"Frames": [[0.1, 1.0]]}, rf"'Frames'\[0\]: must hold {ROW_LENGTH} numbers"),
        # JSON has no NaN: the file is refused as JSON before its rows are read
        ({"Frames": [[*_row()[:-1], float("nan")]]}, r"not valid JSON \(NaN is not JSON"),
        ({"Frames": [[*_row()[:-1], 10 ** 400]]}, r"'Frames'\[0\]: must hold finite numbers"),
        ({"Frames": [[*_row()[:-1], True]]}, r"'Frames'\[0\]: must hold finite numbers"),
        ({"Frames": [_row(0.0), _row()]}, r"'Frames'\[0\]\[0\]: the frame duration must be"),
        ({"Frames": [_row(), _row(1 / 20), _row()]},
         r"'Frames'\[1\]\[0\]: frame 1 lasts 0.05 s, not a whole number"),
    ],
    ids=["no-frames", "empty", "short-row", "nan", "huge", "bool", "zero-duration",
         "odd-duration"],
)
def test_bad_files_name_the_file_and_row(tmp_path: Path, document: dict, expected: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(json.dumps(document))
    with pytest.raises(InputError, match=r"bad\.txt: " + expected):
        read_clip_file(path)


def test_offsets_are_the_urdfs_at_its_loading_scale(deepmimic_motions: Path) -> None:
    urdf = (deepmimic_motions.parents[1] / "humanoid" / "humanoid.urdf").read_text()
    found = {}
    for m in re.finditer(r'<joint name="(\w+)" type="\w+"\s*>(.*?)</joint>', urdf, re.S):
        xyz = re.search(r'<origin[^>]*xyz\s*=\s*"([^"]+)"', m.group(2))
        assert xyz is not None
        found[m.group(1)] = tuple(0.25 * float(v) for v in xyz.group(1).split())
    for joint, offset in DEEPMIMIC_OFFSETS.items():
        np.testing.assert_allclose(offset, found[joint], atol=1e-9, err_msg=joint)


def test_real_clips_keep_their_bone_lengths(deepmimic_motions: Path) -> None:
    for path in sorted(deepmimic_motions.glob("humanoid3d_*.txt")):
        clip = read_clip_file(path)
        assert clip.fps in (16.0, 24.0, 30.0, 60.0), (path.name, clip.fps)
        for joint, parent in ((j, DEEPMIMIC_LAYOUT.parents[k])
                              for k, j in enumerate(DEEPMIMIC_LAYOUT.joints) if k):
            read = clip.confidence[:, 0] > 0  # not the frames filled in (roll has one)
            bone = np.linalg.norm(_at(clip, joint) - clip.positions[:, parent], axis=1)[read]
            np.testing.assert_allclose(bone, np.linalg.norm(DEEPMIMIC_OFFSETS[joint]),
                                       rtol=1e-9, err_msg=f"{path.name} {joint}")
        # metres, Y up, on a floor at 0: some frame has an ankle joint a few cm above it
        lowest = np.minimum(_at(clip, "left_ankle")[:, 1], _at(clip, "right_ankle")[:, 1])
        assert -0.05 < lowest.min() < 0.1, (path.name, lowest.min())
