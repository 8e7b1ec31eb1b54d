"""The kernels compiled ahead of time: built into the cache, loaded without numba, the
just-in-time kernels' results, their arguments checked, and numba's kernels when they cannot be
built."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("numba")

from fvvgraph.detector.matching.engine import _aot, _compile, kernel, search

SMALL = ["means64"]  # the quickest kernel to build (in C, with the rest of the C kernels)


def _means64_args(static: np.ndarray) -> tuple[object, ...]:
    ii = np.array([3, 7, 11], np.int64)
    jj = np.array([4, 9, 2], np.int64)
    return (static, 0, 0, static.shape[0], static.shape[1], 2, ii, jj, np.empty(3))


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A module of means64 built by numba's ahead-of-time compiler (a build child's work: a
    build gives means64 to the C module)."""
    folder = tmp_path_factory.mktemp("kernels") / "key"
    subprocess.run([sys.executable, "-m", _aot._SELF, str(folder), "means64"], check=True)
    assert _aot.build(SMALL, folder=folder) == (1, None)  # there: nothing more to build
    return folder


@pytest.fixture(params=["numba", "C"])
def means64(request: pytest.FixtureRequest, built: Path,
            c_kernels: dict[str, Any]) -> Any:
    """means64 as each kind of module has it: numba's, behind its guard, and the C one."""
    if request.param == "C":
        return c_kernels["means64"]
    return _aot.load(["means64"], built)["means64"]


def test_a_built_module_gives_the_just_in_time_kernel_s_result(built: Path) -> None:
    manifests = list(built.glob("*.json"))
    assert len(manifests) == 1 and not list(built.glob(".build-*"))  # nothing half-written
    assert json.loads(manifests[0].read_text())["kernels"]["means64"][0] == \
        ["array", "float64", 2, True]
    kernels = _aot.load(["means64", "screen"], built)  # screen is not built: left out
    assert list(kernels) == ["means64"]
    static = np.random.default_rng(1).random((20, 16))
    ahead, jit = _means64_args(static), _means64_args(static)
    kernels["means64"](*ahead)
    _compile.kernel("means64")(*jit)
    np.testing.assert_array_equal(ahead[-1], jit[-1])


def test_the_c_module_holds_every_kernel(tmp_path: Path) -> None:
    """One build of a C kernel builds them all, in one module whose manifest names them (they
    check their arguments themselves: no specs), loaded without a guard around them."""
    if _aot._c_toolchain() is None:
        pytest.skip("this Python names no C compiler (sysconfig CC): no C kernels here")
    folder = tmp_path / "key"
    assert _aot.build(SMALL, folder=folder) == (1, None)
    (manifest,) = folder.glob("*.json")
    assert manifest.name == f"{_aot._C_MODULE}.json" and not list(folder.glob(".build-*"))
    text = json.loads(manifest.read_text())
    assert text["kernels"] == dict.fromkeys(sorted(kernel.C_KERNELS))
    assert _aot.build(list(kernel.C_KERNELS), folder=folder) == (len(kernel.C_KERNELS), None)
    kernels = _aot.load(kernel.C_KERNELS, folder)
    assert all(type(fn).__name__ == "builtin_function_or_method" for fn in kernels.values())
    static = np.random.default_rng(1).random((20, 16))
    ahead, jit = _means64_args(static), _means64_args(static)
    kernels["means64"](*ahead)
    _compile.kernel("means64")(*jit)
    np.testing.assert_array_equal(ahead[-1], jit[-1])


@pytest.mark.parametrize(("change", "message"), [
    (lambda a: (a[0].astype(np.float32), *a[1:]), "argument 0 must be a C-contiguous writable "
                                                   "float64[2-d] array, got float32[2-d, C]"),
    (lambda a: (np.asfortranarray(a[0]), *a[1:]), "got float64[2-d, strided]"),
    (lambda a: (*a[:-1], a[-1][::2]), "argument 8 must be a C-contiguous writable float64"),
    (lambda a: (a[0], 0.0, *a[2:]), "argument 1 must be an int, got float"),
    (lambda a: (a[0], True, *a[2:]), "argument 1 must be an int, got bool"),
    (lambda a: a[:-1], "expected 9 arguments, got 8"),
    (lambda a: (a[0][None], *a[1:]), "got float64[3-d, C]"),
    (lambda a: (a[0], np.float64(1.0), *a[2:]), "argument 1 must be an int, got float64"),
    (lambda a: (list(a[0]), *a[1:]), "argument 0 must be a C-contiguous writable float64[2-d] "
                                     "array, got list"),
    (lambda a: (memoryview(a[0]), *a[1:]), "array, got memoryview"),
])
def test_arguments_of_other_types_are_refused_before_the_call(means64: Any, change: object,
                                                               message: str) -> None:
    static = np.random.default_rng(2).random((20, 16))
    with pytest.raises(TypeError, match="kernel means64: ") as info:
        means64(*change(_means64_args(static)))  # type: ignore[operator]
    assert message in str(info.value)


def test_numpy_scalars_are_accepted_as_plain_ones(means64: Any) -> None:
    static = np.random.default_rng(3).random((20, 16))
    plain, numpy_ints = _means64_args(static), list(_means64_args(static))
    numpy_ints[1:6] = [np.int64(v) for v in numpy_ints[1:6]]
    means64(*plain)
    means64(*numpy_ints)
    np.testing.assert_array_equal(plain[-1], numpy_ints[-1])


def test_a_read_only_array_is_refused_where_the_kernel_writes(means64: Any) -> None:
    args = list(_means64_args(np.zeros((20, 16))))
    args[-1].flags.writeable = False  # type: ignore[union-attr]
    with pytest.raises(TypeError, match="argument 8 must be a C-contiguous writable"):
        means64(*args)


def _wrong(spec: list[Any]) -> tuple[object, str]:
    """A value of another type than ``spec`` (a manifest entry) and what a check says of it."""
    if spec[0] == "array":
        return np.zeros((1,) * (int(spec[2]) + 1), spec[1]), f"[{int(spec[2]) + 1}-d, C]"
    if spec[0] == "tuple":
        return (), "a tuple of"
    return ("text", "got str") if spec[0] != "int" else (1.5, "an int, got float")


def _right(spec: list[Any]) -> object:
    if spec[0] == "array":
        return np.zeros((2,) * int(spec[2]), spec[1])
    if spec[0] == "tuple":
        return tuple(_right(item) for item in spec[1])
    return {"int": 0, "bool": False, "float": 0.0}[spec[0]]


def test_the_c_kernels_take_the_arguments_numba_s_do(c_kernels: dict[str, Any]) -> None:
    """Each C kernel checks each argument against the type numba's kernel is compiled for
    (the signature table), with the guard's words: the two cannot drift apart unnoticed."""
    def refusals(fns: tuple[Any, ...], args: list[object]) -> list[str]:
        said = []
        for fn in fns:
            with pytest.raises(TypeError) as info:
                fn(*args)
            said.append(str(info.value))
        return said

    for name in kernel.C_KERNELS:
        specs = [_aot._arg_spec(t) for t in _compile.KERNEL_SIGNATURES[name][1]]
        both = (_aot._guarded(name, lambda *args: None, specs), c_kernels[name])
        for position, spec in enumerate(specs):
            args = [_right(s) for s in specs]
            args[position], said = _wrong(spec)
            guard, c = refusals(both, args)
            assert guard == c, (name, position)
            assert f"kernel {name}: argument {position} must be" in c and said in c
            if spec[0] == "array" and spec[3]:  # written: a read-only array is refused too
                args[position] = _right(spec)
                args[position].flags.writeable = False  # type: ignore[attr-defined]
                guard, c = refusals(both, args)
                assert guard == c and c.endswith(", read-only]"), (name, position)
        guard, c = refusals(both, [_right(s) for s in specs[:-1]])
        assert guard == c and f"expected {len(specs)} arguments" in c


def _key(env: dict[str, str]) -> str:
    """The cache key of a fresh process with numba's CPU target left to the host, changed by
    ``env``."""
    base = {k: v for k, v in os.environ.items()
            if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    code = "from fvvgraph.detector.matching.engine import _aot; print(_aot.cache_key())"
    return subprocess.run([sys.executable, "-c", code], env={**base, **env},
                          capture_output=True, text=True, check=True).stdout.strip()


def test_the_cache_key_follows_the_cpu_target() -> None:
    host = _key({})
    assert _key({}) == host  # the same machine, the same key
    assert _key({"NUMBA_CPU_NAME": "generic"}) != host
    assert _key({"NUMBA_CPU_NAME": "generic", "NUMBA_CPU_FEATURES": "+sse4.2"}) not in (
        host, _key({"NUMBA_CPU_NAME": "generic"}))


def test_switched_off_by_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("FVVGRAPH_KERNELS", raising=False)
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    assert _aot.enabled()
    monkeypatch.setenv("FVVGRAPH_KERNELS", "jit")
    assert not _aot.enabled()
    monkeypatch.setenv("FVVGRAPH_KERNELS", "")
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    assert not _aot.enabled()


def _engine_in_a_fresh_process(env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    """A run of the engine in a new process: what it logged, whether it imported numba, and
    its match points."""
    code = textwrap.dedent("""
        import logging, sys
        logging.basicConfig(level=logging.INFO)
        import numpy as np
        from fvvgraph.clip import Clip
        from fvvgraph.skeleton import SkeletonLayout
        from fvvgraph.detector.matching.engine.search import run_engine
        gen = np.random.default_rng(3)
        t = np.arange(300)[:, None, None] / 9.0
        frames = np.sin(t + gen.normal(size=(1, 5, 3))) * 0.3 + gen.normal(size=(300, 5, 3)) * 0.01
        layout = SkeletonLayout("five", ("a", "b", "c", "d", "e"), (-1, 0, 1, 2, 3))
        clip = Clip(frames, np.ones((300, 5)), 30.0, "clip", layout)
        m = run_engine([clip], "default", threshold="60mm", kernel="numba").matchset
        print("numba" in sys.modules, m.n_matches, list(m.matches["i"][:5]),
              list(m.matches["j"][:5]))
    """)
    return subprocess.run([sys.executable, "-c", code], env={**os.environ, **env},
                          capture_output=True, text=True, check=True)


@pytest.mark.slow
def test_a_first_run_builds_then_the_next_needs_no_numba(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    env = {"FVVGRAPH_KERNEL_CACHE": str(tmp_path)}
    monkeypatch.setenv("FVVGRAPH_KERNEL_CACHE", str(tmp_path))
    monkeypatch.delenv("FVVGRAPH_KERNELS", raising=False)
    complete, masked = kernel.PART_KERNELS["complete"], kernel.PART_KERNELS["masked"]
    assert not _aot.built(complete)
    first = _engine_in_a_fresh_process(env)
    n = len(complete)  # a clip of complete frames: the screen's part alone
    assert f"building {n} ahead-of-time kernels" in first.stderr
    assert f"{n} compiled: first run on this machine or version" in first.stderr
    # What the dispatch asks before it lets small work take the engine: the masked part too
    # where the one C module holding every kernel was built, else not.
    assert _aot.built(complete)
    assert _aot.built(masked) == (_aot._c_toolchain() is not None)
    monkeypatch.setenv("FVVGRAPH_KERNELS", "jit")
    assert not _aot.built(complete)  # built, but not to be used in this process
    monkeypatch.delenv("FVVGRAPH_KERNELS")
    second = _engine_in_a_fresh_process(env)
    assert "building" not in second.stderr
    assert "loaded: compiled ahead of time" in second.stderr
    said = second.stdout.split(maxsplit=1)
    assert said[0] == "False" and int(said[1].split()[0]) > 0  # numba never imported
    jit = _engine_in_a_fresh_process({**env, "FVVGRAPH_KERNELS": "jit"})
    assert jit.stdout.split(maxsplit=1) == ["True", said[1]]  # the same match points


@pytest.mark.slow
def test_without_a_c_compiler_the_engine_keeps_numba_s_kernels(tmp_path: Path) -> None:
    env = {"FVVGRAPH_KERNEL_CACHE": str(tmp_path / "kernels"), "CC": "false",
           "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    done = _engine_in_a_fresh_process(env)
    assert "kernels compiled ahead of time could not be built" in done.stderr
    assert "using numba's just-in-time kernels" in done.stderr
    ahead = _engine_in_a_fresh_process({})  # this machine's built modules
    assert done.stdout.split(maxsplit=1)[1] == ahead.stdout.split(maxsplit=1)[1]
    assert not list((tmp_path / "kernels").rglob("*.so"))
    # The next process does not try again, and says how to.
    again = _engine_in_a_fresh_process(env)
    assert "building" not in again.stderr and "an earlier build on this machine" in again.stderr
    assert len(list((tmp_path / "kernels").rglob(_aot.FAILED))) == 1


def test_a_run_uses_what_was_loaded_ahead_of_time() -> None:
    if not _aot.enabled():
        pytest.skip("switched off here (FVVGRAPH_KERNELS=jit or NUMBA_DISABLE_JIT)")
    from fvvgraph.detector.matching.engine.screen import screen_kernels

    search.warm_up(["complete"])
    assert search._aot_failed == []
    table = screen_kernels()
    assert table["screen"] is kernel.AHEAD_OF_TIME["screen"]
    assert not hasattr(table["screen"], "overloads")  # not numba's dispatcher
    with pytest.raises(KeyError):
        table["no_such_kernel"]


@pytest.mark.slow
def test_a_module_keeps_each_kernel_s_own_floating_point_flags(tmp_path: Path) -> None:
    """ring_filter is compiled with fast-math, forward kinematics must not be: in one module
    (compiled first, a kernel's flags once leaked into the next kernel) the latter still gives
    the numpy reader's positions bit for bit."""
    from fvvgraph.io import bvh

    folder = tmp_path / "key"
    # A build child's work, in this order (a build would order them by their compile time).
    subprocess.run([sys.executable, "-m", _aot._SELF, str(folder), "ring_filter",
                    "forward_kinematics"], check=True)
    assert len(list(folder.glob("*.json"))) == 1  # one module holds both
    assert _aot.build(["ring_filter", "forward_kinematics"], folder=folder) == (2, None)
    text = ["HIERARCHY", "ROOT a", "{", "  OFFSET 0.3 0.9 -0.2",
            "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
            "  JOINT b", "  {", "    OFFSET 0.1 10.7 0.3",
            "    CHANNELS 3 Yrotation Zrotation Xrotation",
            "    End Site", "    {", "      OFFSET 0.2 5.1 -0.4", "    }", "  }", "}", "MOTION"]
    gen = np.random.default_rng(5)
    values = gen.uniform(-180, 180, (200, 9))
    text += ["Frames: 200", "Frame Time: 0.0333333",
             *(" ".join(f"{v:.6f}" for v in row) for row in values)]
    path = tmp_path / "turns.bvh"
    path.write_text("\n".join(text) + "\n")
    saved = dict(bvh._COMPILED)
    try:
        bvh._COMPILED.clear()
        expected = bvh.read_bvh(path, units="m").positions
        bvh.use_compiled_kernels(_aot.load(["forward_kinematics"], folder))
        got = bvh.read_bvh(path, units="m").positions
    finally:
        bvh._COMPILED.clear()
        bvh._COMPILED.update(saved)
    assert got.tobytes() == expected.tobytes()


def _bvh_takes(folder: Path) -> list[Path]:
    """Two BVH takes (2,400 and 1,800 frames: enough frame pairs that even a first run takes
    the engine)."""
    gen = np.random.default_rng(11)
    paths = []
    for k, frames in enumerate((2400, 1800)):
        t = np.arange(frames)[:, None] / (12.0 + 3 * k)
        angles = 25 * np.sin(t + gen.uniform(0, 6, (1, 9))) + gen.normal(0, 0.3, (frames, 9))
        rows = [" ".join(f"{v:.4f}" for v in (0.0, 90.0, 0.0, *row[:3], *row[3:6], *row[6:]))
                for row in angles]
        text = ["HIERARCHY", "ROOT hips", "{", "  OFFSET 0 90 0",
                "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                "  JOINT spine", "  {", "    OFFSET 0 20 0", "    CHANNELS 3 Zrotation Xrotation "
                "Yrotation", "    JOINT head", "    {", "      OFFSET 0 30 0",
                "      CHANNELS 3 Zrotation Xrotation Yrotation", "      End Site", "      {",
                "        OFFSET 0 10 0", "      }", "    }", "  }", "  JOINT leg", "  {",
                "    OFFSET 10 -5 0", "    End Site", "    {", "      OFFSET 0 -80 0", "    }",
                "  }", "}", "MOTION", f"Frames: {frames}", "Frame Time: 0.0333333", *rows]
        paths.append(folder / f"take{k}.bvh")
        paths[-1].write_text("\n".join(text) + "\n")
    return paths


#: A detect in a fresh process: its status, whether it imported numba, and the reader's
#: compiled kernels it had.
_DETECT = ("import sys; from fvvgraph.cli import main; from fvvgraph.io import bvh; "
           "code = main(['-v', 'detect', *sys.argv[1:3], '--out', sys.argv[3]]); "
           "print(code, 'numba' in sys.modules, sorted(bvh._COMPILED))")


def _detect(paths: list[Path], out: Path, **env: str) -> tuple[list[str], str]:
    done = subprocess.run([sys.executable, "-c", _DETECT, *map(str, paths), str(out)],
                          env={**os.environ, **env}, capture_output=True, text=True,
                          check=True)
    return done.stdout.splitlines()[-1].split(maxsplit=2), done.stderr


@pytest.mark.slow
def test_detect_on_bvh_takes_needs_no_numba(tmp_path: Path) -> None:
    """A user's command on BVH takes big enough for the engine: the reader's and the engine's
    kernels compiled ahead of time, numba never imported, and the same matches file as with
    numba's just-in-time kernels (which read with numpy)."""
    paths = _bvh_takes(tmp_path)
    search.warm_up(["complete", "reader"])  # built here if this machine has not yet
    assert _detect(paths, tmp_path / "ahead.json")[0] == \
        ["0", "False", "['forward_kinematics', 'motion_values']"]
    assert _detect(paths, tmp_path / "jit.json", FVVGRAPH_KERNELS="jit")[0] == \
        ["0", "True", "[]"]
    assert (tmp_path / "ahead.json").read_bytes() == (tmp_path / "jit.json").read_bytes()


@pytest.mark.slow
def test_a_first_detect_builds_the_reader_s_kernels_with_the_engine_s(tmp_path: Path) -> None:
    """On a machine's first run the engine's kernels and the reader's are built at once, in C
    (the command reads its takes with numpy meanwhile), and no build is left for later: the
    next process reads with them, and writes the same file."""
    if _aot._c_toolchain() is None:
        pytest.skip("this Python names no C compiler (sysconfig CC): no C kernels here")
    paths = _bvh_takes(tmp_path)
    env = {"FVVGRAPH_KERNEL_CACHE": str(tmp_path / "kernels")}
    said, log = _detect(paths, tmp_path / "first.json", **env)
    # Handed to the reader once built, beside the reading (numpy's until then: the same bits).
    assert said == ["0", "False", "['forward_kinematics', 'motion_values']"]
    n = len(kernel.PART_KERNELS["complete"])
    assert f"building {n} ahead-of-time kernels: " in log and " s (C)" in log
    assert "in the background" not in log
    (folder,) = (tmp_path / "kernels").iterdir()
    assert not _aot.building(folder)
    held = {m.name: sorted(json.loads(m.read_text())["kernels"]) for m in folder.glob("*.json")}
    assert held == {f"{_aot._C_MODULE}.json": sorted(kernel.C_KERNELS)}
    said, log = _detect(paths, tmp_path / "next.json", **env)
    assert said == ["0", "False", "['forward_kinematics', 'motion_values']"]
    assert "building" not in log
    assert (tmp_path / "first.json").read_bytes() == (tmp_path / "next.json").read_bytes()
    assert not list(folder.glob(".build-*"))


@pytest.mark.slow
def test_a_background_build_holds_the_lock_until_its_modules_are_there(tmp_path: Path) -> None:
    """What a run leaves to a process of its own (kernels only wanted later): done on idle CPU
    time, the folder's lock held from the start to the end, and the module there for the next
    run."""
    folder = tmp_path / "key"
    pid = _aot.build_in_background(["cells"], folder)
    assert pid is not None and pid > 0
    assert _aot.building(folder)
    assert _aot.wait_for_background(folder, timeout=300)
    assert sorted(_aot.load(["cells"], folder)) == ["cells"]
    assert not (folder / _aot.FAILED).exists() and not list(folder.glob(".build-*"))


@pytest.mark.slow
def test_where_the_c_module_cannot_be_built_numba_s_compiler_builds_the_kernels(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setattr(_aot, "_build_c", lambda folder, processes: "a compiler that rejects it")
    folder = tmp_path / "key"
    assert _aot.build(SMALL, folder=folder) == (1, None)
    assert "the C kernels could not be built (a compiler that rejects it)" in caplog.text
    (manifest,) = folder.glob("*.json")
    assert manifest.name != f"{_aot._C_MODULE}.json"  # numba's module, its arguments' specs
    assert json.loads(manifest.read_text())["kernels"]["means64"][0] == \
        ["array", "float64", 2, True]
    means64 = _aot.load(SMALL, folder)["means64"]
    static = np.random.default_rng(6).random((20, 16))
    ahead, jit = _means64_args(static), _means64_args(static)
    means64(*ahead)
    _compile.kernel("means64")(*jit)
    np.testing.assert_array_equal(ahead[-1], jit[-1])


def test_a_build_under_way_is_left_to_itself(tmp_path: Path) -> None:
    """While a build holds the folder's lock, none is begun beside it, and a run's wish for
    kernels only wanted later neither waits nor fails."""
    folder = tmp_path / "key"
    assert not _aot.building(folder)
    with _aot._build_lock(folder):
        assert _aot.building(folder)
        assert _aot.build_in_background(SMALL, folder) == 0  # under way: nothing begun
    assert not _aot.building(folder)
    assert _aot.wait_for_background(folder, timeout=1)
    assert not list(folder.glob("*.json"))


def test_kernels_only_wanted_later_are_not_missed_after_a_failed_build(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FVVGRAPH_KERNEL_CACHE", str(tmp_path))
    monkeypatch.delenv("FVVGRAPH_KERNELS", raising=False)
    folder = _aot.kernel_folder()
    folder.mkdir(parents=True)
    (folder / _aot.FAILED).write_text("forward_kinematics: status 1: no compiler\n")
    assert _aot.ready([], later=["forward_kinematics"]) == ({}, 0, None)
    kernels, built, failure = _aot.ready(["means64"])
    assert (kernels, built) == ({}, 0)
    assert failure is not None and "no compiler" in failure and "an earlier build" in failure
    assert not _aot.building(folder)


@pytest.mark.slow
def test_a_background_build_that_fails_says_why(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "key"
    monkeypatch.setenv("CC", "false")  # the new process's compiler: fails at once
    pid = _aot.build_in_background(SMALL, folder)
    assert pid is not None and pid > 0
    assert _aot.building(folder)  # held from the start: handed over, not taken later
    assert _aot.wait_for_background(folder, timeout=300)
    assert "means64" in (folder / _aot.FAILED).read_text()
    assert not list(folder.glob("*.so")) and not list(folder.glob(".build-*"))


def test_a_cache_that_cannot_be_written_leaves_the_engine_on_numba_s_kernels(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocked = tmp_path / "file"
    blocked.write_text("not a folder\n")
    monkeypatch.setenv("FVVGRAPH_KERNEL_CACHE", str(blocked))  # its key folder cannot be made
    monkeypatch.delenv("FVVGRAPH_KERNELS", raising=False)
    kernels, built, failure = _aot.ready(SMALL, later=["motion_values"])
    assert (kernels, built) == ({}, 0)
    assert failure is not None and "cannot be written" in failure and str(blocked) in failure
    assert blocked.read_text() == "not a folder\n"


def test_the_c_kernels_without_fast_math_give_numba_s_bits(c_kernels: dict[str, Any]) -> None:
    """The kernels numba compiles without fast-math (the double scores of single cells, of
    masked blocks, their window means) are compiled in C without contraction: the same
    operations in the same order, so the same bits, NaN and degenerate marks included."""
    gen = np.random.default_rng(4)
    n_joints, fa, fb = 19, 60, 50
    ca, cb = gen.normal(size=(3, n_joints, fa)), gen.normal(size=(3, n_joints, fb))
    va, vb = gen.random((n_joints, fa)) > 0.2, gen.random((n_joints, fb)) > 0.2
    va[:, 7] = False  # a frame with no joint: NaN against everything
    ra, rb = np.hypot(ca[0], ca[2]), np.hypot(cb[0], cb[2])
    for arr in (ca, cb, va, vb, ra, rb):
        arr.flags.writeable = False
    ii, jj = gen.integers(0, fa, 400), gen.integers(0, fb, 400)

    def outputs(k: Any) -> list[np.ndarray]:
        cells, cells_bad = np.empty(400), np.empty(400, bool)
        k["cells"](ca, va, ra, ii, cb, vb, rb, jj, False, True, cells, cells_bad)
        whole, whole_bad = np.empty(400), np.empty(400, bool)
        k["cells_complete"](ca, ra, ii, cb, rb, jj, whole, whole_bad)
        block, block_bad = np.empty((fa - 3, fb - 2)), np.empty((fa - 3, fb - 2), bool)
        k["block_masked"](ca, va, ra, 3, fa, cb, vb, rb, 2, fb, True, False, block, block_bad)
        shape = (fa, fb)
        taps, done, taps_bad = np.zeros(shape), np.zeros(shape, bool), np.zeros(shape, bool)
        k["taps64"](ca, ra, cb, rb, 0, 0, fa, fb, 2, ii, jj, taps, done, taps_bad)
        means = np.empty(400)
        k["means64"](taps, 0, 0, fa, fb, 2, ii, jj, means)
        return [cells, cells_bad, whole, whole_bad, block, block_bad, taps, done, taps_bad, means]

    numba = {name: _compile.kernel(name) for name in c_kernels}
    for got, want in zip(outputs(c_kernels), outputs(numba), strict=True):
        assert got.tobytes() == want.tobytes()
    assert np.isnan(outputs(c_kernels)[0][ii == 7]).all()
