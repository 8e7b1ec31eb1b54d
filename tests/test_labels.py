"""labels.toml: exact names, patterns, default labels, errors."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fvvgraph.errors import InputError
from fvvgraph.labels import LabelTable, default_label, read_labels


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
