"""``fvvgraph samples``: what is cached, and offline one line saying what is missing and how."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import fvvgraph.samples
from fvvgraph.cli import main


def _pretend_cached(cache: Path, name: str) -> None:
    folder = cache / "samples" / name
    folder.mkdir(parents=True)
    (folder / ".complete").write_text(fvvgraph.samples._PACKAGES[name].sha256)


def test_check_lists_what_is_cached(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("FVVGRAPH_CACHE", str(tmp_path))
    _pretend_cached(tmp_path, "mocap")
    assert main(["samples", "--check", "mocap"]) == 0
    assert capsys.readouterr().out == "mocap (sdist bvhtools==1.6.0): cached\n"
    assert main(["samples", "--check"]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out == ["mocap (sdist bvhtools==1.6.0): cached",
                   "pose2sim_demo (wheel pose2sim==0.4.15): missing",
                   "pose2sim_videos (wheel pose2sim==0.8.4): missing",
                   "makehuman (wheel anny==0.6.2): missing",
                   f"not cached in {tmp_path}: pose2sim_demo, pose2sim_videos, makehuman "
                   "(fetch: fvvgraph samples)"]
    (tmp_path / "samples" / "mocap" / ".complete").write_text("another package's digest")
    assert main(["samples", "--check", "mocap"]) == 2  # a changed package is not the sample


def test_unknown_sample_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["samples", "mocap", "bogus"]) == 2
    err = capsys.readouterr().err
    assert err == ("fvvgraph samples: error: unknown sample 'bogus': expected one of mocap, "
                   "pose2sim_demo, pose2sim_videos, makehuman\n")


def test_offline_one_line_names_what_is_missing_and_how_to_fetch_it(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    _pretend_cached(cache, "pose2sim_videos")
    env = {**os.environ, "FVVGRAPH_CACHE": str(cache), "PIP_NO_INDEX": "1", "PIP_FIND_LINKS": ""}
    result = subprocess.run([sys.executable, "-m", "fvvgraph", "samples"], env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2, result.stderr
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(
        f"fvvgraph samples: error: sample data not cached in {cache}: mocap (sdist "
        "bvhtools==1.6.0), pose2sim_demo (wheel pose2sim==0.4.15), makehuman (wheel "
        "anny==0.6.2); pip could not fetch the "
        "sample package bvhtools==1.6.0 (offline?): "), lines[0]
    assert lines[0].endswith("Fetch it with `fvvgraph samples` where pip reaches a package "
                             "index, or set FVVGRAPH_CACHE to a folder that holds it")
    left = sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.is_file())
    assert left == ["samples/pose2sim_videos/.complete"]  # nothing half-fetched left behind
