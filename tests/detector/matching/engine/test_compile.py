"""The first run's kernel compilation on every core: the signature table holds the engine to
what it really calls, and a child process fills numba's disk cache for this one."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from numba import types

pytest.importorskip("numba")

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.engine import (
    _compile,
    _numba_kernels,
    _numba_screen,
    kernel,
    search,
)
from fvvgraph.detector.matching.engine.features import frame_features
from fvvgraph.detector.matching.engine.kernel import PART_KERNELS
from fvvgraph.detector.matching.engine.tiles import PairJob, Settings, filtered_cells
from fvvgraph.skeleton import SkeletonLayout

TWO_JOINTS = """HIERARCHY
ROOT a
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT b
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
1 2 3 0 0 0  0 0 0
1 2 3 90 0 0  0 10 0
"""

#: Kernels only other kernels call: compiled into their callers, never from Python.
CALLEES = {"cell_masked", "cell_complete", "candidate_runs", "row_stats", "tap_bound"}


def _run_every_kernel() -> None:
    """Tiny engine runs that call every kernel: clips of complete frames and with a missing
    joint, an absolute threshold (the bounds, the screen, the guided probe), and scattered
    cells (probes and samples, which only big runs take)."""
    gen = np.random.default_rng(0)
    complete = gen.normal(size=(48, 4, 3))
    masked = complete.copy()
    masked[5, 1] = np.nan
    layout = SkeletonLayout("warm-up", ("a", "b", "c", "d"), (-1, 0, 1, 2))
    settings = Settings(window=2, self_exclusion=10, local_minima=True, rescale=True,
                        floor=False, low=-np.inf, high=np.inf, kernel="numba")
    for frames in (complete, masked):
        clip = Clip(frames, np.ones(frames.shape[:2]), 30.0, "warm-up", layout)
        search.run_engine([clip], "default", threshold="1.0", workers=1, kernel="numba")
        features = frame_features(clip)
        filtered_cells(PairJob.make(0, 0, features, features, "numba"),
                       np.array([0, 3]), np.array([20, 30]), settings)


@pytest.fixture
def just_in_time(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The process on numba's just-in-time kernels, whatever was loaded ahead of time."""
    monkeypatch.setenv("FVVGRAPH_KERNELS", "jit")
    monkeypatch.setattr(search, "_warmed", set())
    saved = dict(kernel.AHEAD_OF_TIME)
    kernel.AHEAD_OF_TIME.clear()
    yield
    kernel.AHEAD_OF_TIME.update(saved)


def _writable(signature: tuple[object, ...]) -> tuple[object, ...]:
    return tuple(t.copy(readonly=False) if isinstance(t, types.Array) else t for t in signature)


@pytest.mark.usefixtures("just_in_time")
def test_the_table_lists_every_kernel_with_the_signature_the_engine_calls(tmp_path: Path) -> None:
    search.warm_up()
    _run_every_kernel()  # a kernel called with other types than the table's gets a second one
    dispatchers = {name: d for m in (_numba_kernels, _numba_screen)
                   for name, d in vars(m).items()
                   if hasattr(d, "signatures") and d.py_func.__module__ == m.__name__}
    # The BVH reader's, called the way read_bvh calls them.
    from fvvgraph.io import _bvh_kernels, bvh

    saved = dict(bvh._COMPILED)
    bvh.use_compiled_kernels({"motion_values": _bvh_kernels.motion_values,
                              "forward_kinematics": _bvh_kernels.forward_kinematics})
    try:
        path = tmp_path / "two.bvh"
        path.write_text(TWO_JOINTS)
        bvh.read_bvh(path, units="m")
    finally:
        bvh._COMPILED.clear()
        bvh._COMPILED.update(saved)
    dispatchers.update({name: getattr(_bvh_kernels, name) for name in PART_KERNELS["reader"]})
    called = {name for name, d in dispatchers.items() if d.signatures} - CALLEES
    assert called == set(_compile.KERNEL_SIGNATURES)
    for name, (module, signature) in _compile.KERNEL_SIGNATURES.items():
        d = dispatchers[name]
        assert d.py_func.__module__.endswith(module)
        if name in PART_KERNELS["reader"]:
            # read_bvh passes arrays it made, writable where the table (and the compiled
            # module's check) accepts either: its read-only inputs.
            assert [_writable(s) for s in d.signatures] == [_writable(signature)], name
        else:
            assert d.signatures == [signature], name
    assert sorted(n for part in _compile.PART_KERNELS.values() for n in part) == \
        sorted(_compile.KERNEL_SIGNATURES)
    # Unused in the table's kernels: block_complete (the screen does its work).
    assert set(dispatchers) - called - CALLEES <= {"block_complete", "_horner",
                                                   "_cos_sin_degrees", "_product"}
    # The warm-up readied every just-in-time kernel (the reader's are ahead of time only).
    assert _compile.missing_kernels(set(_compile.KERNEL_SIGNATURES)
                                    - set(PART_KERNELS["reader"])) == []
    # What the ahead-of-time compiler is told each kernel returns.
    for name, d in dispatchers.items():
        if name in _compile.KERNEL_SIGNATURES:
            assert d.overloads[d.signatures[0]].signature.return_type == \
                _compile.KERNEL_RESULTS[name], name


def test_shares_are_balanced_and_cover_each_kernel_once() -> None:
    names = list(_compile.KERNEL_SIGNATURES)
    groups = kernel.shares(names, 2)
    assert sorted(n for s in groups for n in s) == sorted(names)
    loads = [sum(kernel.COMPILE_SECONDS[n] for n in s) for s in groups]
    assert max(loads) - min(loads) <= max(kernel.COMPILE_SECONDS.values())
    assert kernel.shares(names[:1], 2) == [names[:1]]


def _run(code: str, cache: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=False)


def test_a_child_compiles_into_the_cache_another_process_loads(tmp_path: Path) -> None:
    check = ("from fvvgraph.detector.matching.engine import _compile as c; "
             "print(c.missing_kernels(['means64', 'window_bound']))")
    assert _run(check, tmp_path).stdout.split() == ["['means64',", "'window_bound']"]
    done = subprocess.run([sys.executable, "-m", _compile.__name__, "means64"],
                          env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)},
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert _run(check, tmp_path).stdout.split() == ["['window_bound']"]


def test_compile_missing_shares_the_work_with_a_child(tmp_path: Path) -> None:
    code = ("import logging; logging.basicConfig(level=logging.INFO); "
            "from fvvgraph.detector.matching.engine import _compile as c; "
            "print(c.compile_missing(['means64', 'window_bound'], processes=2)); "
            "print(c.missing_kernels(['means64', 'window_bound'])); "
            "print(c.compile_missing(['means64', 'window_bound'], processes=2))")
    done = _run(code, tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:3] == ["1", "[]", "0"]
    assert "compiling 2 kernels missing from numba's cache" in done.stderr
    assert "in 2 processes" in done.stderr


def test_unknown_kernels_are_refused() -> None:
    assert _compile.main(["no_such_kernel"]) == 2
