"""The same files on any x86-64 or ARM64 CPU: detect, build and walk under narrowed SIMD dispatch.

numpy picks its SIMD kernels from the CPU at run time (``NPY_DISABLE_CPU_FEATURES`` narrows the
choice) and OpenBLAS picks a kernel per CPU family (``OPENBLAS_CORETYPE`` overrides it); each can
change a sum's last bit. The engine and the BVH reader run the C extension's kernels, or numpy's
without it (``FVVGRAPH_KERNELS=numpy``), which must write the same files.
One machine plays several CPUs here: the demo's clips (the two real takes segmented as the demo
does, the first :data:`PER_LABEL` clips of each label and take) go through ``fvvgraph detect``
(the engine and ``--exact-dense``, both presets), ``fvvgraph build`` and ``fvvgraph walk`` (a
seeded random walk and a goal walk) in one subprocess per environment, and every file written
must be byte-identical to the default environment's and the engine's to the direct path's.

Each subprocess also reports what it ran with (numpy's dispatched SIMD targets, OpenBLAS's kernel,
the C kernels or numpy's), so a narrowing that did not take effect fails rather than passes
unnoticed.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # network: the conftest marks it (the mocap_takes fixture)

#: Clips per label and take: 22 clips, 1806 frames (the demo uses all 144).
PER_LABEL = 2
#: ``fvvgraph build`` options per preset. The paper's threshold (the 5 % quantile, no local
#: minima) keeps ~76 000 match points on these clips, a 150 000-edge graph whose schema check
#: alone takes over a minute to read back; its graph keeps the ~19 000 below 0.8 m summed over
#: the 22 joints (~36 mm per joint; every label survives pruning), a decision on the scores'
#: last bits too, without the cut check (at 30 mm per joint it leaves no walk to stop here); the
#: default preset's graph goes through the cut check, measured on the clips.
BUILD = {"paper": ("--max-cost", "0.8", "--max-jump", "none"), "default": ()}
PRESETS = tuple(BUILD)
PATHS = {"engine": (), "direct": ("--exact-dense",)}
FILES = ("matches.json", "graph.json", "walk_random.json", "walk_goal.json")
#: Files written once per environment (not per preset and path).
TAKE_FILES = ("takes.json",)
#: Variables this test sets; the default environment runs with none of them.
_CONTROLLED = ("NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES", "OPENBLAS_CORETYPE",
               "FVVGRAPH_KERNELS")

_DRIVER = """
import json, sys
from pathlib import Path

from fvvgraph.cli import main

root, clips = Path(sys.argv[1]), sys.argv[2:]
for preset, build in {build!r}.items():
    for path, extra in {paths!r}.items():
        out = root / preset / path
        steps = [
            ["detect", *clips, "--preset", preset, *extra, "--out", str(out / "matches.json")],
            ["build", str(out / "matches.json"), "--prune", "labels", *build,
             "--out", str(out / "graph.json")],
            ["walk", str(out / "graph.json"), "--random", "300", "--seed", "7",
             "--out", str(out / "walk_random.json")],
            ["walk", str(out / "graph.json"), "--to", "GOAL",
             "--out", str(out / "walk_goal.json")],
        ]
        for argv in steps:
            if "GOAL" in argv:  # stand, walk, stop: those the pruned graph kept
                from fvvgraph.graph.io import read_graph

                kept = read_graph(out / "graph.json").labels
                at = argv.index("GOAL")
                argv[at:at + 1] = [x for x in ("stand", "walk", "stop") if x in kept]
            status = main(argv)
            if status:
                sys.exit(f"fvvgraph {{' '.join(argv)}}: exit status {{status}}")

# The takes themselves: forward kinematics and segmentation must not move with the CPU either.
import hashlib
from fvvgraph.io.mocap import read_bvh
from fvvgraph.detector.segment import segment_take

read = {{}}
for take in {takes!r}:
    clip = read_bvh(take)
    read[clip.name] = {{"positions": hashlib.sha256(clip.positions.tobytes()).hexdigest(),
                       "segments": [[c.name, c.take_start, c.n_frames, list(c.labels)]
                                    for c in segment_take(clip)]}}
(root / "takes.json").write_text(json.dumps(read, indent=1))

import numpy, threadpoolctl
from fvvgraph._compiled import kernels_name

blas = sorted({{(i["internal_api"], str(i.get("architecture")))
                for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"}})
(root / "runtime.json").write_text(json.dumps({{
    "numpy_simd": numpy.show_config(mode="dicts")["SIMD Extensions"].get("found", []),
    "kernels": kernels_name(), "blas": blas}}))
"""


def _numpy_dispatch() -> list[str]:
    """The SIMD targets this numpy dispatches at run time (only these can be disabled)."""
    simd = np.show_config(mode="dicts")["SIMD Extensions"]
    return [*simd.get("found", []), *simd.get("not found", [])]


def _blas_kernels() -> set[str]:
    import threadpoolctl

    return {str(i.get("architecture")) for i in threadpoolctl.threadpool_info()
            if i["internal_api"] == "openblas"}


def _other_openblas_kernel() -> str:
    """An OpenBLAS kernel family other than this CPU's, that this CPU can run."""
    if platform.machine().lower() in ("aarch64", "arm64"):
        return "NEOVERSEN1" if "armv8" in {k.lower() for k in _blas_kernels()} else "ARMV8"
    return "Nehalem" if "sandybridge" in {k.lower() for k in _blas_kernels()} else "Sandybridge"


def environments() -> dict[str, dict[str, str]]:
    """Name -> the variables that make this machine play another CPU."""
    dispatch = _numpy_dispatch()
    avx512 = [t for t in dispatch if "AVX512" in t or t == "X86_V4"]
    envs: dict[str, dict[str, str]] = {"default": {}}
    if avx512:
        envs["numpy-without-avx512"] = {"NPY_DISABLE_CPU_FEATURES": " ".join(avx512)}
    if dispatch:  # AVX2/FMA3 (X86_V3) and AVX-512 off on x86-64, ASIMD extensions on ARM64
        envs["numpy-baseline-only"] = {"NPY_DISABLE_CPU_FEATURES": " ".join(dispatch)}
    envs["openblas-other-kernel"] = {"OPENBLAS_CORETYPE": _other_openblas_kernel()}
    # An older CPU without the C extension: numpy's kernels, narrowed, another BLAS kernel.
    envs["numpy-kernels-older-cpu"] = {**envs.get("numpy-baseline-only", {}),
                                       **envs["openblas-other-kernel"],
                                       "FVVGRAPH_KERNELS": "numpy"}
    return envs


def _differences(a: Any, b: Any, where: str = "") -> Iterator[str]:
    """Where two JSON documents differ: ``"matches.score[17]: 48.87982421024692 vs ..."``."""
    if isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
        for key in a:
            yield from _differences(a[key], b[key], f"{where}.{key}" if where else key)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            yield from _differences(x, y, f"{where}[{k}]")
    elif a != b or type(a) is not type(b):
        yield f"{where}: {a!r} vs {b!r}"


def _compare(path: Path, reference: Path) -> str | None:
    if path.read_bytes() == reference.read_bytes():
        return None
    found = list(_differences(json.loads(path.read_text()), json.loads(reference.read_text())))
    first = found[0] if found else "same values, different bytes"
    return f"{len(found)} values differ, first {first}"


@pytest.fixture(scope="module")
def demo_clips(mocap_takes: list[Path], tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The demo's clips of the two real takes, saved as .npz (in the demo's order)."""
    from fvvgraph.clip import save_clip
    from fvvgraph.demo.mocap import select_clips
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_bvh

    folder = tmp_path_factory.mktemp("dispatch") / "clips"
    segmented = [clip for path in mocap_takes for clip in segment_take(read_bvh(path))]
    clips = select_clips(segmented, PER_LABEL)
    assert {c.labels[0] for c in clips} >= {"stand", "start", "walk", "stop", "turn"}
    return [save_clip(c, folder / f"{c.name}.npz") for c in clips]


def _run(name: str, overrides: dict[str, str], root: Path, clips: list[Path],
         takes: list[Path]) -> Path:
    out = root / name
    env = {k: v for k, v in os.environ.items() if k not in _CONTROLLED} | overrides
    code = _DRIVER.format(paths={k: list(v) for k, v in PATHS.items()},
                          build={k: list(v) for k, v in BUILD.items()},
                          takes=[str(t) for t in takes])
    result = subprocess.run([sys.executable, "-c", code, str(out), *map(str, clips)], env=env,
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"{name} ({overrides}): {result.stderr[-3000:]}"
    return out


def test_same_files_on_every_dispatch_and_both_paths(demo_clips: list[Path],
                                                     mocap_takes: list[Path]) -> None:
    envs = environments()
    root = demo_clips[0].parent.parent
    # two at a time: the machine's two cores; the results do not depend on the load
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {name: pool.submit(_run, name, overrides, root, demo_clips, mocap_takes)
                   for name, overrides in envs.items()}
        outs = {name: future.result() for name, future in futures.items()}

    took_effect = []
    for name, overrides in envs.items():
        runtime = json.loads((outs[name] / "runtime.json").read_text())
        still = set(overrides.get("NPY_DISABLE_CPU_FEATURES", "").split()) & set(
            runtime["numpy_simd"])
        if still:
            took_effect.append(f"{name}: numpy still dispatches {sorted(still)}")
        if overrides.get("FVVGRAPH_KERNELS") == "numpy" and runtime["kernels"] != "numpy":
            took_effect.append(f"{name}: the kernels are {runtime['kernels']}, not numpy's")
        kernel = overrides.get("OPENBLAS_CORETYPE")
        if kernel and {arch.lower() for api, arch in runtime["blas"]
                       if api == "openblas"} != {kernel.lower()}:
            took_effect.append(f"{name}: the BLAS kernels are {runtime['blas']}, not {kernel}")
    from fvvgraph._compiled import kernels_name

    default_kernels = json.loads((outs["default"] / "runtime.json").read_text())["kernels"]
    if default_kernels != kernels_name():
        took_effect.append(f"default: the kernels are {default_kernels}, not {kernels_name()}")
    assert not took_effect, "narrowing did not take effect: " + "; ".join(took_effect)

    reference = outs["default"]
    differ = []
    for name, out in outs.items():
        for file in TAKE_FILES:
            found = _compare(out / file, reference / file)
            if found is not None:
                differ.append(f"{name} {file} vs default {file}: {found}")
        for preset in PRESETS:
            for path in PATHS:
                for file in FILES:
                    if name == "default" and path == "engine":
                        continue
                    got = out / preset / path / file
                    against = reference / preset / "engine" / file
                    found = _compare(got, against)
                    if found is not None:
                        differ.append(f"{name} {preset}/{path}/{file} vs default {preset}/engine/"
                                      f"{file}: {found}")
    assert not differ, f"{len(differ)} files differ:\n" + "\n".join(differ)
