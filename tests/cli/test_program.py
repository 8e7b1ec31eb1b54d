"""The ``fvvgraph`` program as a user's shell runs it (``python -m fvvgraph``, the console
script's entry point ``fvvgraph.cli:run``): its status and output reach the caller through a
pipe, whether it ends at once or waits for a thread still running."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from fvvgraph.clip import Clip, save_clip
from fvvgraph.detector.matching.matchpoints import read_matches
from fvvgraph.skeleton import SkeletonLayout


def _program(*words: str, code: str = "from fvvgraph.cli import run; run()",
             cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code, *words], capture_output=True,
                          text=True, cwd=cwd, timeout=300, check=False)


def test_the_program_reports_what_main_does(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    layout = SkeletonLayout("test", tuple(f"j{k}" for k in range(5)), (-1, 0, 1, 2, 0))
    t = 2 * np.pi * np.arange(120) / 20
    pos = (rng.normal(size=(5, 3)) * 0.3 + np.sin(t)[:, None, None] * rng.normal(size=(5, 3))
           * 0.1 + rng.normal(size=(120, 5, 3)) * 0.005)
    save_clip(Clip(pos, np.ones((120, 5)), 30.0, "walk", layout), tmp_path / "walk.npz")
    out = tmp_path / "m.json"
    done = _program("detect", "walk.npz", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # Everything printed reaches the pipe, the last line too.
    assert done.stdout.splitlines()[-1] == f"wrote {out}"
    assert read_matches(out).n_matches == int(done.stdout.split(" match points")[0].split()[-1])
    bad = _program("detect", "missing.npz", "--out", str(tmp_path / "x.json"), cwd=tmp_path)
    assert bad.returncode == 2 and "missing.npz" in bad.stderr and not bad.stdout
    assert not (tmp_path / "x.json").exists()


def test_the_program_waits_for_a_thread_still_running(tmp_path: Path) -> None:
    """A command that leaves a (non-daemon) thread running exits as the interpreter does: after
    the thread, with main's status."""
    code = ("import threading, time\n"
            "import fvvgraph.cli as cli\n"
            "def late():\n"
            "    time.sleep(0.3)\n"
            "    print('thread done', flush=True)\n"
            "def main():\n"
            "    threading.Thread(target=late).start()\n"
            "    print('main done')\n"
            "    return 3\n"
            "cli.main = main\n"
            "cli.run()\n")
    done = _program(code=code, cwd=tmp_path)
    assert done.returncode == 3
    assert done.stdout.splitlines() == ["main done", "thread done"]
