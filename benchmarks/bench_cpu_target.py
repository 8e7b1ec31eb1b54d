"""Which x86-64 level the C kernels are compiled for: the engine's speed at each, same results.

Run: ``python benchmarks/bench_cpu_target.py [--rounds 5] [--levels x86-64 x86-64-v2 ...]``
(from the repository, with a C compiler; x86-64 only).

Builds the extension once per level (``FVVGRAPH_X86_BASELINE``, as setup.py reads it; ``native``
is this machine's own CPU, for comparison only: a wheel cannot use it), then times the engine on
the two real takes (default preset, one thread) in a fresh process per level and round, the
levels alternated, and reports each level's median CPU seconds (CPU time, not wall clock: the
machine's other work slows it less) and the match points' digest, which must be the same at
every level. docs/kernels.md cites the figures that settled the baseline.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

_TIMED = r"""
import hashlib, importlib.util, sys, time
spec = importlib.util.spec_from_file_location("fvvgraph._c_kernels", sys.argv[1])
module = importlib.util.module_from_spec(spec)
sys.modules["fvvgraph._c_kernels"] = module
spec.loader.exec_module(module)
from fvvgraph.detector.matching.engine.search import run_engine
from fvvgraph.io.mocap import read_bvh
from fvvgraph.samples import mocap_takes

takes = [read_bvh(p) for p in mocap_takes()]
run_engine([takes[0].slice(0, 300, name="w")], "default", workers=1, kernel="c")
start = time.process_time()
result = run_engine(takes, "default", workers=1, kernel="c").matchset
seconds = time.process_time() - start
digest = hashlib.sha256(b"".join(result.matches[k].tobytes() for k in sorted(result.matches)))
print(seconds, digest.hexdigest()[:16])
"""


def _build(level: str, into: Path) -> Path:
    """The extension compiled for ``level``, in ``into``."""
    env = {**os.environ, "FVVGRAPH_X86_BASELINE": level}
    subprocess.run([sys.executable, "setup.py", "--quiet", "build_ext", "--force",
                    "--build-lib", str(into / "lib"), "--build-temp", str(into / "tmp")],
                   cwd=ROOT, env=env, check=True, capture_output=True)
    (found,) = (into / "lib" / "fvvgraph").glob("_c_kernels*")
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--levels", nargs="+",
                        default=["x86-64", "x86-64-v2", "x86-64-v3", "native"])
    args = parser.parse_args()
    if platform.machine().lower() not in ("x86_64", "amd64"):
        print(f"x86-64 levels only; this machine is {platform.machine()}")
        return
    with tempfile.TemporaryDirectory(prefix="bench_cpu_target_") as tmp:
        built = {level: _build(level, Path(tmp) / level) for level in args.levels}
        seconds: dict[str, list[float]] = {level: [] for level in args.levels}
        digests: dict[str, set[str]] = {level: set() for level in args.levels}
        for _ in range(args.rounds):
            for level, path in built.items():
                out = subprocess.run([sys.executable, "-c", _TIMED, str(path)], cwd=ROOT,
                                     check=True, capture_output=True, text=True).stdout.split()
                seconds[level].append(float(out[0]))
                digests[level].add(out[1])
    base = float(np.median(seconds["x86-64-v2"])) if "x86-64-v2" in seconds else None
    print(f"the two real takes, default preset, one thread: engine CPU seconds (median of "
          f"{args.rounds}, levels alternated; load average {os.getloadavg()[0]:.1f})")
    for level in args.levels:
        median = float(np.median(seconds[level]))
        ratio = f", {base / median:.2f}x x86-64-v2's speed" if base else ""
        print(f"  {level:10s}: {median:.3f} s ({', '.join(f'{s:.3f}' for s in seconds[level])})"
              f"{ratio}; match points {', '.join(sorted(digests[level]))}")
    every = set().union(*digests.values())
    print(f"same match points at every level: {len(every) == 1}")


if __name__ == "__main__":
    main()
