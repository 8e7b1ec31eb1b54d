"""labels.toml: exact names, patterns, default labels, errors."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fvvgraph.errors import InputError
from fvvgraph.labels import LabelRange, LabelTable, default_label, read_labels


@pytest.mark.parametrize(
    ("name", "expected"),
    [("walk_03", "walk"), ("turn-left-2", "turn-left"), ("walk", "walk"), ("stop03", "stop"),
     ("start walking 1", "start walking"), ("walk_01[40:62]", "walk"), ("007", "007"),
     ("take_2.5", "take")],
    ids=["underscore", "dash", "plain", "glued", "spaces", "slice", "digits-only", "dots"],
)
def test_default_label(name: str, expected: str) -> None:
    assert default_label(name) == expected


@given(st.from_regex(r"[a-z]+([_-][a-z]+)*", fullmatch=True), st.integers(0, 999),
       st.sampled_from(["_", "-", "", " ", "."]))
def test_default_label_strips_any_trailing_number(base: str, number: int, sep: str) -> None:
    assert default_label(f"{base}{sep}{number:02d}") == base


def test_read_labels(tmp_path: Path) -> None:
    path = tmp_path / "labels.toml"
    path.write_text('[clips]\nwalk_01 = ["walk"]\nstart_02 = ["start", "walk"]\n'
                    '[patterns]\n"stop*" = ["stop"]\n"*_02" = ["second", "walk"]\n'
                    'idle = "stand"\n')
    table = read_labels(path)
    assert table.labels_for("walk_01") == ("walk",)
    assert table.labels_for("start_02") == ("start", "walk", "second")
    assert table.labels_for("stop_05") == ("stop",)
    assert table.labels_for("turn_07") == ("turn",)  # not in the file: default label
    assert table.explicit_labels("turn_07") == ()
    assert table.labels_for("idle") == ("stand",)
    assert table.labels_for("Stop_1") == ("Stop",)  # patterns are case-sensitive
    assert table.source == str(path)


def test_empty_table() -> None:
    table = LabelTable()
    assert not table
    assert table.labels_for("walk_2") == ("walk",)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[clips]\nwalk_01 = 3\n", r"labels.toml: \[clips\] 'walk_01': must be a list of "
         r"non-empty label strings, got 3"),
        ('[patterns]\n"w*" = ["walk", 2]\n', r"labels.toml: \[patterns\] 'w\*': must be a list"),
        ('[clips]\nwalk_01 = [""]\n', r"\[clips\] 'walk_01': must be a list of non-empty"),
        ('clips = ["walk"]\n', r"labels.toml: \[clips\] must be a table"),
        ('[clip]\nwalk_01 = ["walk"]\n', r"labels.toml: unknown section\(s\) \['clip'\]"),
        ("[clips\n", r"labels.toml: not valid TOML"),
    ],
    ids=["number", "mixed-list", "empty-label", "not-a-table", "unknown-section", "broken"],
)
def test_bad_labels_name_file_and_key(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "labels.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=expected):
        read_labels(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"labels\.toml: file not found"):
        read_labels(tmp_path / "labels.toml")


def test_read_ranges(tmp_path: Path) -> None:
    path = tmp_path / "labels.toml"
    path.write_text('[clips]\nwalk_01 = ["walk"]\n'
                    '[[ranges]]\ntake = "session"\nstart = 1.5\nstop = 3\nlabels = "jump"\n'
                    '[[ranges]]\ntake = "session"\nstart_frame = 120\nlabels = ["dance", "loop"]\n'
                    '[[ranges]]\ntake = "other"\nstop = 2\nlabels = ["wave hello"]\n')
    table = read_labels(path)
    assert table.labels_for("walk_01") == ("walk",)
    jump, dance = table.ranges_for("session")
    assert (jump.labels, jump.unit, jump.frames(30.0, 300)) == (("jump",), "s", (45, 90))
    assert (dance.labels, dance.frames(30.0, 300)) == (("dance", "loop"), (120, 300))
    assert jump.frames(24.0, 300) == (36, 72)  # the same seconds at another rate
    # half-open to a millionth of a frame: 1/3 s at 30 fps starts at frame 10, not 11
    third = LabelRange("t", ("x",), 1 / 3, 1.0)
    assert third.frames(30.0, 30) == (10, 30)
    (other,) = table.ranges_for("other")
    assert other.frames(60.0, 600) == (0, 120)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('[[ranges]]\nstart = 1\nlabels = ["x"]\n', r"\[\[ranges\]\] 1: 'take' must name a take"),
        ('[[ranges]]\ntake = "t"\nstart = 1\n', r"\[\[ranges\]\] 1: needs 'labels'"),
        ('[[ranges]]\ntake = "t"\nlabels = [3]\n', r"\[\[ranges\]\] 1: 'labels': must be a list"),
        ('[[ranges]]\ntake = "t"\nstart = 2\nstop = 1\nlabels = ["x"]\n',
         r"start 2.0 must come before stop 1.0"),
        ('[[ranges]]\ntake = "t"\nstart = -1\nlabels = ["x"]\n',
         r"'start' must be a number of seconds >= 0, got -1"),
        ('[[ranges]]\ntake = "t"\nstart = nan\nlabels = ["x"]\n', r"'start' must be a number"),
        ('[[ranges]]\ntake = "t"\nstart_frame = 1.5\nlabels = ["x"]\n',
         r"'start_frame' must be an integer frame >= 0, got 1.5"),
        ('[[ranges]]\ntake = "t"\nstart_frame = 99999999999999999\nlabels = ["x"]\n',
         r"'start_frame' must be an integer frame"),
        ('[[ranges]]\ntake = "t"\nstart = 1\nstop_frame = 9\nlabels = ["x"]\n',
         r"give start/stop \(seconds\) or start_frame/stop_frame, not both"),
        ('[[ranges]]\ntake = "t"\nbegin = 1\nlabels = ["x"]\n', r"unknown key\(s\) \['begin'\]"),
        ('[[ranges]]\ntake = "t"\nstart = 1\nstop = 3\nlabels = ["x"]\n'
         '[[ranges]]\ntake = "t"\nstart = 2\nlabels = ["y"]\n',
         r"\[\[ranges\]\] 1 and \[\[ranges\]\] 2 of take 't' overlap"),
        ('ranges = 3\n', r"ranges must be an array of tables"),
    ],
    ids=["no-take", "no-labels", "bad-labels", "reversed", "negative", "nan", "fraction",
         "huge", "mixed-units", "unknown-key", "overlap", "not-an-array"],
)
def test_bad_ranges_name_file_and_entry(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "labels.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=expected):
        read_labels(path)
    with pytest.raises(InputError, match=r"labels\.toml"):
        read_labels(path)


def test_a_range_outside_its_take_is_refused() -> None:
    with pytest.raises(InputError, match=r"\[10.0, 20.0\)s leaves take 't' \(300 frames, 10 s"):
        LabelRange("t", ("x",), 10.0, 20.0).frames(30.0, 300)
    with pytest.raises(InputError, match="holds no frame"):
        LabelRange("t", ("x",), 1.01, 1.02).frames(30.0, 300)
