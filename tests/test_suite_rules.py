"""The suite's own rules: markers say what a test needs; ``importorskip`` is for optional packages.

The conftest's sample guard is exercised in inner pytest sessions (subprocesses over a copy of
``tests/conftest.py``) with a pip that has no index, so nothing is ever fetched.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import fvvgraph.samples

TESTS = Path(__file__).parent

_INI = """\
[pytest]
addopts = --strict-markers -p no:cacheprovider
filterwarnings = error
markers =
    network: needs the sample data
    slow: takes more than a few seconds
"""


def test_importorskip_names_only_optional_third_party_packages() -> None:
    found = []
    for path in sorted(TESTS.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "importorskip" and node.args
                    and isinstance(node.args[0], ast.Constant)
                    and str(node.args[0].value).split(".")[0] == "fvvgraph"):
                found.append(f"{path.relative_to(TESTS)}:{node.lineno}: {node.args[0].value}")
    assert not found, "the project's own modules are imported, never skipped: " + "; ".join(found)


def _session(folder: Path, tests: str, *args: str, cache: Path) -> subprocess.CompletedProcess[str]:
    """Run pytest on ``tests`` (a test module's source) beside a copy of the suite's conftest."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(TESTS / "conftest.py", folder / "conftest.py")
    (folder / "pytest.ini").write_text(_INI)
    (folder / "test_inner.py").write_text(tests)
    env = {**os.environ, "FVVGRAPH_CACHE": str(cache), "PIP_NO_INDEX": "1", "PIP_FIND_LINKS": ""}
    return subprocess.run([sys.executable, "-m", "pytest", "-q", *args], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=300)


_INNER = """
import subprocess
import sys

import pytest

import fvvgraph.samples

@pytest.fixture
def first_take(mocap_takes):
    return mocap_takes[0]

def test_through_a_fixture(first_take):
    assert first_take.exists()

def test_needs_nothing():
    pass

def test_in_process():
    fvvgraph.samples.mocap_takes()

def test_in_a_subprocess():
    code = "import fvvgraph.samples as s; s.pose2sim_demo()"
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
"""


def test_offline_a_session_needing_samples_stops_at_once_with_one_line(tmp_path: Path) -> None:
    cache = tmp_path / "empty-cache"
    stopped = _session(tmp_path / "s", _INNER, cache=cache)
    assert stopped.returncode == 4, stopped.stdout + stopped.stderr  # pytest's usage error
    lines = stopped.stderr.strip().splitlines()
    assert len(lines) == 1, stopped.stderr
    assert lines[0].startswith(f"ERROR: the selected tests need sample data not cached in {cache}: "
                               "mocap (sdist bvhtools==1.6.0);"), lines[0]
    assert "pose2sim" not in lines[0]  # only what the selected tests need
    assert "`make samples`" in lines[0] and "`make test-fast`" in lines[0]
    assert "passed" not in stopped.stdout and "failed" not in stopped.stdout


def test_the_marker_follows_the_fixtures_and_unmarked_tests_cannot_reach_samples(
        tmp_path: Path) -> None:
    # samples the session's cache claims to hold: without the guard both unmarked tests pass
    cache = tmp_path / "cache"
    for name in ("mocap", "pose2sim_demo"):
        folder = cache / "samples" / name
        folder.mkdir(parents=True)
        (folder / ".complete").write_text(fvvgraph.samples._PACKAGES[name].sha256)
    before = sorted(cache.rglob("*"))
    ran = _session(tmp_path / "s", _INNER, "-m", "not network", "-rA", cache=cache)
    assert ran.returncode == 1, ran.stdout + ran.stderr
    assert "2 failed, 1 passed, 1 deselected" in ran.stdout  # test_through_a_fixture: network
    assert "PASSED test_inner.py::test_needs_nothing" in ran.stdout
    assert ("test_inner.py::test_in_process reaches the sample data ('mocap') but is not marked "
            "network: request the 'mocap_takes' fixture") in ran.stdout
    assert "FAILED test_inner.py::test_in_a_subprocess" in ran.stdout
    assert sorted(cache.rglob("*")) == before
