"""The engine's kernels compiled ahead of time: extension modules a process loads without numba.

numba's disk cache spares a process the compiling, not numba itself: importing numba and the
implementations its cached kernels link against, then loading them, cost a fresh process about
0.6 s on this project's 2-core reference machine, more than the engine spends on two whole takes.
So the kernels of :data:`._compile.KERNEL_SIGNATURES` are also built into small extension
modules: importing one takes under a millisecond and needs neither numba nor llvmlite.

* Every kernel (:data:`.kernel.C_KERNELS`) is written in C as well (``_c/``: each the numba
  kernel of its name, line for line), and the platform's C compiler (the one Python was built
  with, or ``CC``) compiles them into one module: about 2 s of CPU, spread over the cores,
  where numba's front end took about 9 s for the kernels of complete frames alone, and a first
  run on a machine waits for them.
* numba's ahead-of-time compiler (``numba.pycc``) builds them where the C module cannot be
  built (a compiler that rejects it, say).
* The BVH reader's two (:mod:`fvvgraph.io._bvh_kernels`: the MOTION numbers and forward
  kinematics, bit for bit the numpy reader's) are handed down to :mod:`fvvgraph.io.bvh`
  (:func:`hand_to_reader`, :func:`load_reader`): the reader, below the engine, never builds or
  imports compiled code itself.

They are built once per machine and version — at install (``make venv`` warms the engine up)
or on a first run — the C module by as many compiler processes at once as there are cores,
numba's modules in up to ``os.cpu_count()`` child processes, one module each; a build without a
C compiler (pycc links its modules with the platform's too), or any other failure, leaves the
engine on numba's just-in-time kernels, as without this module, and says why in
``build-failed.txt``. A first run waits only for the kernels it calls: others it would only
like (the BVH reader's, which it reads without), if not built with those, are built after them
by a process of its own (:func:`build_in_background`, the way ``git gc --auto`` runs) on CPU
time no other process wants, for the processes after it. One build at a time holds the key
folder's lock (``.build.lock``): another that needs it waits, and a run that would begin one in
the background while one is under way leaves it to that.

The modules are kept in :func:`kernel_folder`: ``$FVVGRAPH_KERNEL_CACHE`` or the ``kernels``
folder of fvvgraph's cache, one subfolder per :func:`cache_key` — the kernels' source, the
versions of numba, llvmlite, numpy and Python, the compiler named by ``CC``/``LDSHARED``, and the
CPU: its model and the instruction sets the operating system reports, and
``NUMBA_CPU_NAME``/``NUMBA_CPU_FEATURES``. Code is generated for that CPU with the features
numba's just-in-time compiler would use (the C module: ``-march=native``, or the
``NUMBA_CPU_NAME``), so a numba module is the kernel the just-in-time compiler makes here, in a
file. A module is written under a temporary name and renamed, its manifest (which kernels it
holds, and their argument types) last: a reader sees whole modules or none, and two processes
building at once only repeat each other's work.

A pycc function converts its arguments to the types it was compiled for without checking them,
where numba's dispatcher would compile another version: :func:`load` therefore wraps each kernel
in a check of its arguments' types against the manifest (a few microseconds a call) that raises
``TypeError`` instead of reading memory wrongly. The C module makes the same checks itself, in
the same words.

``FVVGRAPH_KERNELS=jit`` keeps a process on the just-in-time kernels (as does
``NUMBA_DISABLE_JIT``, under which the kernels run as Python).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import logging
import os
import platform
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

try:
    import fcntl
except ImportError:  # not on Windows: no build in the background, builds not serialised
    fcntl = None  # type: ignore[assignment]

from fvvgraph._io import cache_dir
from fvvgraph.detector.matching.engine.kernel import C_KERNELS, C_PARTS, PART_KERNELS, shares

__all__ = ["FAILED", "build", "build_in_background", "building", "built", "cache_key", "enabled",
           "hand_to_reader", "kernel_folder", "load", "load_reader", "ready",
           "wait_for_background"]

log = logging.getLogger(__name__)

_ENGINE = Path(__file__).resolve().parent
#: The files whose text the kernels are made of: their modules, what they import at module level
#: (constants) and how they are compiled.
_PACKAGE = _ENGINE.parents[2]
#: The C kernels' sources (:data:`.kernel.C_KERNELS`).
_C_SOURCES = _ENGINE / "_c"
_SOURCES = (_ENGINE / "_numba_kernels.py", _ENGINE / "_numba_screen.py",
            _ENGINE / "screen_layout.py", _ENGINE / "_compile.py", Path(__file__).resolve(),
            _ENGINE.parent / "canonical.py", _PACKAGE / "io" / "_bvh_kernels.py",
            _PACKAGE / "canonical_math.py", *sorted(_C_SOURCES.glob("*.[ch]")))
#: Version files of the packages a module's code depends on (found without importing them).
_VERSION_FILES = (("numba", "_version.py"), ("llvmlite", "_version.py"),
                  ("numpy", "version.py"))
_PREFIX = "_fvvgraph_kernels_"
#: This module, by name (``__name__`` is ``__main__`` in a build process).
_SELF = "fvvgraph.detector.matching.engine._aot"
#: The manifest's format (bumped when what it records changes).
_FORMAT = 1


def enabled() -> bool:
    """Whether this process may use ahead-of-time kernels (not with ``FVVGRAPH_KERNELS=jit``
    or ``NUMBA_DISABLE_JIT``, nor without numba, which builds them)."""
    if os.environ.get("FVVGRAPH_KERNELS", "").strip().lower() == "jit":
        return False
    if os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0"):
        return False
    return importlib.util.find_spec("numba") is not None


def _cpu_identity() -> str:
    """The CPU as code generation sees it: on Linux the first processor's model and the
    instruction-set flags the kernel reports (a hypervisor's masking included); elsewhere
    LLVM's own reading of the host (its import costs a few tens of milliseconds)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        wanted = ("vendor_id", "cpu family", "model", "model name", "flags", "features",
                  "cpu implementer", "cpu architecture", "cpu variant", "cpu part", "isa",
                  "processor")
        lines: list[str] = []
        with cpuinfo.open(encoding="utf-8", errors="replace") as f:
            for line in f:
                if not line.strip():
                    if lines:
                        break  # the first processor's block is enough
                    continue
                key, _, value = line.partition(":")
                if key.strip().lower() in wanted and key.strip().lower() != "processor":
                    lines.append(f"{key.strip().lower()}={' '.join(sorted(value.split()))}")
        if lines:
            return "\n".join(lines)
    import llvmlite.binding as llvm

    return f"{llvm.get_host_cpu_name()}\n{llvm.get_host_cpu_features().flatten()}"


def _version_text(package: str, filename: str) -> str:
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return f"{package}: absent"
    path = Path(next(iter(spec.submodule_search_locations))) / filename
    try:
        return f"{package}: {path.read_text(encoding='utf-8')}"
    except OSError:
        return f"{package}: {path} unreadable"


@functools.cache
def cache_key() -> str:
    """What the modules depend on, hashed (see the module docstring); computed once a process."""
    h = hashlib.sha256(f"format {_FORMAT}\n".encode())
    for path in _SOURCES:
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    for package, filename in _VERSION_FILES:
        h.update(_version_text(package, filename).encode() + b"\0")
    h.update(f"{sys.implementation.cache_tag} {sys.platform} {platform.machine()}\0"
             .encode())
    for name in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NUMBA_OPT", "CC", "LDSHARED"):
        h.update(f"{name}={os.environ.get(name, '')}\0".encode())
    h.update(_cpu_identity().encode())
    return h.hexdigest()[:20]


def kernel_folder() -> Path:
    """Where this machine's modules are: ``$FVVGRAPH_KERNEL_CACHE`` or ``kernels`` in fvvgraph's
    cache, then the :func:`cache_key`."""
    root = os.environ.get("FVVGRAPH_KERNEL_CACHE")
    return (Path(root) if root else cache_dir() / "kernels") / cache_key()


# --- loading ---------------------------------------------------------------------------------

_LOADED: dict[str, Any] = {}  # module file -> module, once a process


def _check_for(spec: Any, kernel: str, position: int) -> Callable[[Any], None]:
    """A check that an argument matches ``spec`` (a manifest entry), raising ``TypeError``."""
    def refuse(value: Any, expected: str) -> None:
        got = (f"{value.dtype}[{value.ndim}-d, {'C' if value.flags.c_contiguous else 'strided'}"
               f"{'' if value.flags.writeable else ', read-only'}]"
               if isinstance(value, np.ndarray) else type(value).__name__)
        raise TypeError(f"kernel {kernel}: argument {position} must be {expected}, got {got}")

    kind = spec[0]
    if kind == "array":
        dtype, ndim, writable = np.dtype(spec[1]), int(spec[2]), bool(spec[3])
        expected = f"a C-contiguous {'writable ' if writable else ''}{dtype}[{ndim}-d] array"

        def check_array(value: Any) -> None:
            if not (type(value) is np.ndarray and value.dtype == dtype and value.ndim == ndim
                    and value.flags.c_contiguous and (value.flags.writeable or not writable)):
                refuse(value, expected)
        return check_array
    if kind == "tuple":
        items = [_check_for(s, kernel, position) for s in spec[1]]

        def check_tuple(value: Any) -> None:
            if not (isinstance(value, tuple) and len(value) == len(items)):
                refuse(value, f"a tuple of {len(items)}")
            for check, item in zip(items, value, strict=True):
                check(item)
        return check_tuple
    accepted: tuple[type, ...] = {
        "int": (int, np.integer), "bool": (bool, np.bool_), "float": (float, np.floating),
    }[kind]
    exclude: tuple[type, ...] = (bool, np.bool_) if kind == "int" else ()

    def check_scalar(value: Any) -> None:
        if not isinstance(value, accepted) or isinstance(value, exclude):
            refuse(value, f"a{'n' if kind == 'int' else ''} {kind}")
    return check_scalar


def _guarded(name: str, fn: Callable[..., Any], specs: list[Any]) -> Callable[..., Any]:
    """``fn`` with its arguments checked against ``specs`` first.

    The checks are written out as one function's code (a tile's kernels take up to 26
    arguments, and a loop of per-argument checks held the interpreter for 12 ms of a
    two-take run): each argument's common case (an array of the exact dtype, shape and
    layout, or a plain int, bool or float) is one inline test; anything else is handed to the
    argument's full check (:func:`_check_for`), which accepts it or says what was expected.
    """
    checks = [_check_for(spec, name, k) for k, spec in enumerate(specs)]
    n = len(checks)
    env: dict[str, Any] = {"fn": fn, "checks": checks, "ndarray": np.ndarray, "n": n,
                           "name": name}
    lines = ["def kernel(*args):",
             "    if len(args) != n:",
             "        raise TypeError(f'kernel {name}: expected {n} arguments, got {len(args)}')"]
    if n:
        lines.append(f"    {', '.join(f'a{k}' for k in range(n))}, = args")
    for k, spec in enumerate(specs):
        value = f"a{k}"
        if spec[0] == "array":
            env[f"dtype{k}"] = np.dtype(spec[1])
            common = (f"type({value}) is ndarray and {value}.ndim == {int(spec[2])} and "
                      f"{value}.dtype == dtype{k} and {value}.flags.c_contiguous"
                      + (f" and {value}.flags.writeable" if spec[3] else ""))
        elif spec[0] in ("int", "bool", "float"):
            common = f"type({value}) is {spec[0]}"
        else:  # a tuple: its full check
            common = "False"
        lines.append(f"    if not ({common}):")
        lines.append(f"        checks[{k}]({value})")
    lines.append("    return fn(*args)")
    # Only fixed text and integers enter the code (a manifest's dtype and names stay values).
    exec("\n".join(lines), env)
    kernel: Callable[..., Any] = env["kernel"]
    kernel.__name__ = kernel.__qualname__ = name
    kernel.__doc__ = f"The ahead-of-time kernel {name}, its arguments' types checked."
    return kernel


def _manifests(folder: Path) -> dict[str, tuple[Path, list[Any] | None]]:
    """kernel -> (module file, argument specs or None where the module checks them), from the
    folder's whole modules."""
    found: dict[str, tuple[Path, list[Any] | None]] = {}
    if not folder.is_dir():
        return found
    for manifest in sorted(folder.glob(f"{_PREFIX}*.json")):
        try:
            text = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue  # unreadable: built again if needed
        module = folder / str(text.get("file", ""))
        if text.get("format") != _FORMAT or not module.is_file():
            continue
        for name, specs in text.get("kernels", {}).items():
            found.setdefault(name, (module, specs))
    return found


def _import(path: Path) -> Any:
    module = _LOADED.get(str(path))
    if module is None:
        name = path.name.split(".", 1)[0]
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"{path}: not an extension module")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        _LOADED[str(path)] = module
    return module


def load(names: Iterable[str], folder: Path | None = None) -> dict[str, Callable[..., Any]]:
    """Those of kernels ``names`` whose modules are built, loaded and guarded (the others are
    left out; a module that fails to load is reported and left out too)."""
    folder = kernel_folder() if folder is None else folder
    found = _manifests(folder)
    out: dict[str, Callable[..., Any]] = {}
    for name in names:
        if name not in found:
            continue
        path, specs = found[name]
        try:
            module = _import(path)
        except ImportError as exc:
            log.warning("ahead-of-time kernels: could not load %s (%s)", path, exc)
            continue
        fn = getattr(module, name)
        # The C module checks its arguments itself, as the guard would (no specs recorded).
        out[name] = fn if specs is None else _guarded(name, fn, specs)
    return out


# --- building --------------------------------------------------------------------------------


def _share_module(names: Sequence[str]) -> str:
    return _PREFIX + hashlib.sha256(" ".join(sorted(names)).encode()).hexdigest()[:12]


_LOCK = ".build.lock"
#: Whether a build can run in the background here (:func:`build_in_background`): it needs
#: ``flock`` for its lock and ``posix_spawn`` to hand it over.
_BEHIND = fcntl is not None and hasattr(os, "posix_spawn")


def _lock_file(folder: Path, name: str = _LOCK) -> int:
    folder.mkdir(parents=True, exist_ok=True)
    return os.open(folder / name, os.O_RDWR | os.O_CREAT, 0o644)


@contextlib.contextmanager
def _build_lock(folder: Path, name: str = _LOCK) -> Iterator[None]:
    """Hold the folder's lock ``name`` (the build's, by default), waiting for whoever holds it
    (no lock where the platform has no ``flock``: two builds then only repeat each other's
    work)."""
    if fcntl is None:
        yield
        return
    fd = _lock_file(folder, name)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def building(folder: Path | None = None) -> bool:
    """Whether a build holds the lock of ``folder`` (default: this machine's key) now."""
    folder = kernel_folder() if folder is None else folder
    if fcntl is None or not (folder / _LOCK).is_file():
        return False
    fd = _lock_file(folder)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def wait_for_background(folder: Path | None = None, timeout: float = 600.0) -> bool:
    """Wait up to ``timeout`` seconds for a build of ``folder`` under way (begun in the
    background by a run, or by another process) to end; whether none is under way now."""
    _reap()
    deadline = time.monotonic() + timeout
    while building(folder):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    _reap()
    return True


def build(names: Sequence[str], folder: Path | None = None,
          processes: int | None = None) -> tuple[int, str | None]:
    """Build modules for kernels ``names`` in up to ``processes`` child processes at once (default:
    the machine's cores), one module per child: ``(kernels built, why some were not or None)``.
    A build of the same folder under way elsewhere is waited for first; kernels it built are
    not built again (but counted)."""
    folder = kernel_folder() if folder is None else folder
    with _build_lock(folder):
        return _build_locked(names, folder, processes)


def _build_locked(names: Sequence[str], folder: Path,
                  processes: int | None) -> tuple[int, str | None]:
    names = sorted(set(names))
    done = set(_manifests(folder))
    todo = [name for name in names if name not in done]
    if not todo:
        return len(names), None
    folder.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    how, failures = [], []
    c_failure = None
    if any(name in C_KERNELS for name in todo):
        c_failure = _build_c(folder, processes)
        if c_failure is None:
            how.append("C")
        else:  # numba's compiler then (it links with the same C compiler: it may well fail too)
            log.warning("the C kernels could not be built (%s): numba's ahead-of-time compiler "
                        "builds them instead", c_failure)
    # numba's compiler builds whatever the C module does not hold.
    done = set(_manifests(folder))
    left = [name for name in todo if name not in done]
    built = len(names) - len(left)
    children = _start_pycc(folder, left, processes)
    for share, child in children:
        _, err = child.communicate()
        if child.returncode == 0:
            built += len(share)
        else:
            last = err.decode(errors="replace").strip().splitlines()[-1:]
            failures.append(f"{', '.join(share) or 'the C parts'}: status {child.returncode}: "
                            f"{' '.join(last) or 'no message'}")
    if failures and c_failure is not None:  # numba's could not stand in: both reasons
        failures.insert(0, f"the C kernels: {c_failure}")
    if children:
        how.append(f"numba in {len(children)} processes")
    log.info("building %d ahead-of-time kernels: %.2f s (%s)", len(todo),
             time.perf_counter() - started, ", ".join(how) or "none built")
    return built, "; ".join(failures) or None


def _start_pycc(folder: Path, names: Sequence[str], processes: int | None,
                ) -> list[tuple[list[str], Any]]:
    """Begin building kernels ``names`` with numba's ahead-of-time compiler in up to
    ``processes`` children (default: the machine's cores), one module each: (share, child)."""
    import subprocess

    if not names:
        return []
    # The C parts every module links are compiled once (_c_parts), by the child they are
    # shared out to as one more piece of work, first thing; the others link them at the end.
    work = list(names) if (folder / _C_PARTS / _C_PARTS_LIST).is_file() else [*names, C_PARTS]
    groups = shares(work, max(1, min(processes or os.cpu_count() or 1, len(work))))
    children = []
    for group in groups:
        share = [name for name in group if name != C_PARTS]
        flag = ["--c-parts"] if C_PARTS in group else []
        children.append((share, subprocess.Popen(
            [sys.executable, "-m", _SELF, *flag, str(folder), *share],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)))
    return children


#: Builds this process began in the background (pids), reaped once they end.
_SPAWNED: list[int] = []


def _reap() -> None:
    for pid in list(_SPAWNED):
        with contextlib.suppress(ChildProcessError):
            if os.waitpid(pid, os.WNOHANG)[0] == 0:
                continue  # still building
        _SPAWNED.remove(pid)


def build_in_background(names: Sequence[str], folder: Path | None = None) -> int | None:
    """Begin a build of kernels ``names`` in a process of its own, at the lowest priority, that
    outlives this one, and return at once: its pid, 0 if a build of the folder is under way
    already, or None where this platform cannot (no ``flock`` or ``posix_spawn``: build them
    with :func:`build` instead).

    The folder's lock is taken here and handed to the new process, which holds it until it is
    done, so no run in between can think no build under way. It writes ``build-failed.txt`` if
    a module cannot be built, as :func:`ready` does.
    """
    folder = kernel_folder() if folder is None else folder
    _reap()
    if not _BEHIND:
        return None
    fd = _lock_file(folder)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return 0
        argv = [sys.executable, "-m", _SELF, "--background", str(_LOCK_FD), str(folder),
                *sorted(set(names))]
        # Inheritable, should it already be descriptor 3 (then the copy below is none, and
        # leaves the flag as it was).
        os.set_inheritable(fd, True)
        null = os.devnull
        actions = [(os.POSIX_SPAWN_DUP2, fd, _LOCK_FD),  # first: fd may be 0 to 2
                   (os.POSIX_SPAWN_OPEN, 0, null, os.O_RDONLY, 0),
                   (os.POSIX_SPAWN_OPEN, 1, null, os.O_WRONLY, 0),
                   (os.POSIX_SPAWN_OPEN, 2, null, os.O_WRONLY, 0)]
        # Its own process group, so that a ^C at the terminal after this command leaves it be;
        # not its own session, which Linux would schedule as a group of its own, beside the
        # user's, at their priority whatever its own (autogroups).
        pid = os.posix_spawn(sys.executable, argv, os.environ, file_actions=actions,
                             setpgroup=0)
    finally:
        os.close(fd)  # the lock stays held by the new process's copy
    _SPAWNED.append(pid)
    log.info("building %d ahead-of-time kernels in the background (process %d): %s",
             len(set(names)), pid, ", ".join(sorted(set(names))))
    return pid


#: The descriptor a background build holds the folder's lock on.
_LOCK_FD = 3


#: Left in the key's folder when a build failed: later processes do not try again (without a C
#: compiler each attempt would cost seconds) until it is deleted or the key changes.
FAILED = "build-failed.txt"


def built(names: Iterable[str]) -> bool:
    """Whether kernels ``names`` are built on this machine and may be used here (loading them
    then takes milliseconds); never builds."""
    return enabled() and set(names) <= set(_manifests(kernel_folder()))


def ready(names: Sequence[str], later: Sequence[str] = (),
          ) -> tuple[dict[str, Callable[..., Any]], int, str | None]:
    """Kernels ``names`` loaded, those not yet built built first:
    ``(kernels, how many were built, why some could not be or None)``.

    Kernels ``later`` are loaded if built (by now, or with ``names``: the C module holds the
    reader's and the engine's), else not waited for: once ``names`` are ready, a build of them
    is begun in the background (:func:`build_in_background`) unless one is under way (built
    with ``names`` where the platform cannot build in the background).
    """
    folder = kernel_folder()
    kernels = load([*names, *later], folder)
    missing = [name for name in names if name not in kernels]
    behind = [name for name in later if name not in kernels and name not in names]
    if not (missing or behind):
        return kernels, 0, None
    marker = folder / FAILED
    if marker.is_file():
        if not missing:
            return kernels, 0, None  # later kernels are not missed
        reason = marker.read_text(encoding="utf-8", errors="replace").strip()
        return kernels, 0, f"{reason} (an earlier build on this machine; delete {marker} to " \
                           "try again)"
    if behind and not _BEHIND:  # no build in the background here: built now
        missing, behind = missing + behind, []
    try:
        built, failure = build(missing, folder) if missing else (0, None)
        kernels.update(load([*missing, *behind], folder))
        behind = [name for name in behind if name not in kernels]
        if failure is not None:
            _write_atomic(marker, (failure + "\n").encode())
        elif behind and build_in_background(behind, folder) == 0:
            log.info("ahead-of-time kernels %s are being built by another process",
                     ", ".join(behind))
    except OSError as exc:  # a cache that cannot be written (read-only, full): numba's then
        return kernels, 0, f"the kernel cache {folder} cannot be written ({exc})"
    return kernels, built, failure


def _idle() -> None:
    """Put this process (and the processes it starts, which inherit it) on the CPU time no
    other process wants: ``SCHED_IDLE`` where there is one, else the lowest priority."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        with contextlib.suppress(OSError):
            os.nice(19)


def _build_behind(folder: Path, names: Sequence[str]) -> int:
    """A background build's work (its process holds the folder's lock on :data:`_LOCK_FD`,
    and runs :func:`_idle`)."""
    try:
        _, failure = _build_locked(names, folder, None)
    finally:
        os.close(_LOCK_FD)  # released as soon as the modules are, before the interpreter ends
    if failure is not None:
        _write_atomic(folder / FAILED, (failure + "\n").encode())
        return 1
    return 0


def hand_to_reader(kernels: dict[str, Callable[..., Any]]) -> None:
    """Give the BVH reader its kernels among ``kernels``
    (:func:`fvvgraph.io.bvh.use_compiled_kernels`)."""
    from fvvgraph.io.bvh import use_compiled_kernels

    mine = {name: kernels[name] for name in PART_KERNELS["reader"] if name in kernels}
    if mine:
        use_compiled_kernels(mine)


def load_reader() -> bool:
    """Hand the BVH reader its kernels if this machine has them built (never builds: a first run
    reads with numpy while the engine's are built, and leaves the reader's to a build in the
    background); whether it did. A few milliseconds."""
    if not enabled():
        return False
    kernels = load(PART_KERNELS["reader"])
    hand_to_reader(kernels)
    return len(kernels) == len(PART_KERNELS["reader"])


def _arg_spec(ty: Any) -> list[Any]:
    """A numba type as a manifest entry: ``["array", dtype, ndim, writable]``,
    ``["tuple", [...]]``, or ``["int"|"bool"|"float"]``."""
    from numba import types
    from numba.np.numpy_support import as_dtype

    if isinstance(ty, types.Array):
        if ty.layout != "C":
            raise TypeError(f"{ty}: only C-contiguous arrays are checked")
        return ["array", str(as_dtype(ty.dtype)), ty.ndim, bool(ty.mutable)]
    if isinstance(ty, types.BaseTuple):
        return ["tuple", [_arg_spec(t) for t in ty.types]]  # type: ignore[attr-defined]
    if isinstance(ty, types.Boolean):
        return ["bool"]
    if isinstance(ty, types.Integer):
        return ["int"]
    if isinstance(ty, types.Float):
        return ["float"]
    raise TypeError(f"{ty}: no check for this argument type")


def _write_atomic(path: Path, data: bytes) -> None:
    import tempfile

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _pycc(module: str) -> Any:
    """numba's ahead-of-time compiler for module ``module``, set up as this build wants."""
    from numba.pycc import CC

    # The C parts pycc links in (numba's runtime and helpers, the module's init code) are half
    # of a first run's wait at the platform's -O3 -g; the kernels call into them only to
    # allocate their scratch arrays, once a call, so they are built unoptimised (appended: the
    # last -O and -g given win; read when the compiler is set up, in CC's constructor).
    if "-O0 -g0" not in os.environ.get("CFLAGS", ""):
        os.environ["CFLAGS"] = f"{os.environ.get('CFLAGS', '')} -O0 -g0".strip()
    cc = CC(module, source_module=__name__)
    cc.target_cpu = "host"  # NUMBA_CPU_NAME when set, as the just-in-time compiler
    cc.verbose = False
    # Only the module's own C part (its init code, numba's helpers and runtime): the C support
    # of numba's typed containers, which pycc links into every module, serves no kernel here,
    # and compiling it cost each build process about half a second.
    cc._mixin_sources = [source for source in cc._mixin_sources
                         if source == "modulemixin.c"]
    return cc


def _compile_module(folder: Path, names: Sequence[str]) -> None:
    """Compile kernels ``names`` into one module in ``folder`` (the child's work)."""
    import tempfile
    from unittest import mock

    import numba.pycc.compiler as pycc_compiler
    from numba.core.codegen import AOTCPUCodegen, JITCPUCodegen
    from numba.core.cpu import CPUTargetOptions

    from fvvgraph.detector.matching.engine._compile import KERNEL_RESULTS, KERNEL_SIGNATURES, kernel

    module = _share_module(names)
    cc = _pycc(module)
    # The C parts are the same for every module but for the name of their init function,
    # which the module's own code calls: compiled once under one name (_c_parts), and each
    # module's code calls that one.
    cc._init_function = f"pycc_init_{_C_PARTS_MODULE}"
    cc._compile_mixins = lambda build_dir: _c_parts(cc, folder)
    options: dict[Any, dict[str, Any]] = {}
    specs: dict[str, list[Any]] = {}
    for name in names:
        dispatcher = kernel(name)
        args = KERNEL_SIGNATURES[name][1]
        cc.export(name, KERNEL_RESULTS[name](*args))(dispatcher.py_func)
        # pycc compiles with default flags: the kernel's own (nogil, fastmath, boundscheck)
        # are passed on below, so that the module's code is the just-in-time kernel's.
        # Every one set, also where the kernel leaves it at numba's default (a kernel without
        # fast-math must not take another's).
        own = dispatcher.targetoptions
        options[dispatcher.py_func] = {key: own.get(key, False)
                                       for key in ("nogil", "fastmath", "boundscheck")}
        specs[name] = [_arg_spec(t) for t in args]
    real_compile = pycc_compiler.compile_extra

    def compile_extra(typingctx: Any, targetctx: Any, func: Any, args: Any, return_type: Any,
                      flags: Any, locals: Any, library: Any) -> Any:
        own = type(flags)(copy_from=flags)  # its own values (copy.copy would share them)
        CPUTargetOptions.parse_as_flags(own, options[func])
        own.no_compile = True
        return real_compile(typingctx, targetctx, func, args, return_type, own,
                            locals=locals, library=library)

    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp, \
            mock.patch.object(pycc_compiler, "compile_extra", compile_extra), \
            mock.patch.object(AOTCPUCodegen, "_customize_tm_features",
                              JITCPUCodegen._customize_tm_features):
        cc.output_dir = tmp
        cc.compile()
        output = Path(tmp) / cc.output_file
        # Loaded once here before it is published: a module that would not load (a symbol
        # of the C parts left out above, say) fails the build, and the engine stays on the
        # just-in-time kernels, instead of every process trying and building it again.
        _import(output)
        final = folder / cc.output_file
        os.replace(output, final)
    manifest = {"format": _FORMAT, "file": final.name, "kernels": specs,
                "numba": __import__("numba").__version__}
    _write_atomic(folder / f"{module}.json",
                  (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode())


#: The C kernels' module (:data:`.kernel.C_KERNELS`, from ``_c/``), in the key's folder.
_C_MODULE = _PREFIX + "c"
#: Its sources, the longest to compile first: the Python face (``module.c``), which is not
#: hot, quickly; the others for speed, those whose numba kernels take fast-math with
#: contraction into fused multiply-adds, the rest (the reader's among them: the numpy reader's
#: bits) without.
_C_FILES = ("screen.c", "bound.c", "module.c", "masked.c", "refine.c", "reader.c")
_C_CONTRACT = ("screen.c", "bound.c")


def _c_toolchain() -> tuple[list[str], list[str]] | None:
    """The C compiler and the extension linker Python was built with (``CC`` and ``LDSHARED``
    from the environment first, as setuptools has them), or None where Python names none."""
    import shlex
    import shutil
    import sysconfig

    cc = sysconfig.get_config_var("CC")
    ldshared = sysconfig.get_config_var("LDSHARED")
    if not cc or not ldshared:
        return None
    wanted = os.environ.get("CC")
    if not wanted and shutil.which(shlex.split(cc)[0]) is None and shutil.which("cc"):
        wanted = "cc"  # a Python built elsewhere names its builder's compiler: this one's
    if wanted:  # the linker follows the compiler, unless named too
        if "LDSHARED" not in os.environ and ldshared.startswith(cc):
            ldshared = wanted + ldshared[len(cc):]
        cc = wanted
    ldshared = os.environ.get("LDSHARED") or ldshared
    return shlex.split(cc), shlex.split(ldshared)


def _c_flags() -> list[str]:
    """How the compute sources are compiled: optimised for this machine's CPU, as numba's
    just-in-time compiler would (``NUMBA_CPU_NAME`` names another; ``generic``: the compiler's
    baseline), without fast-math (the build adds whether products and sums may be contracted
    into fused multiply-adds: see ``_c/kernels.h``)."""
    cpu = os.environ.get("NUMBA_CPU_NAME", "").strip() or "host"
    x86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")
    target = [] if cpu == "generic" else [
        f"{'-march' if x86 else '-mcpu'}={'native' if cpu == 'host' else cpu}"]
    return ["-O3", *target, "-fno-math-errno", "-fno-trapping-math"]


def _c_constants(folder: Path) -> None:
    """``constants.h`` in ``folder``: the canonical series the reader's kernels evaluate, as
    fvvgraph.canonical_math has them (repr: each the same double again)."""
    from fvvgraph.canonical_math import _COS, _DEG, _SIN

    if len(_COS) != len(_SIN):
        raise ValueError("canonical_math: the sine and cosine series differ in length")
    lines = [f"#define FVV_SERIES {len(_COS)}",
             f"static const double FVV_DEG = {_DEG!r};",
             f"static const double FVV_COS[] = {{{', '.join(map(repr, _COS))}}};",
             f"static const double FVV_SIN[] = {{{', '.join(map(repr, _SIN))}}};"]
    (folder / "constants.h").write_text("\n".join(lines) + "\n", encoding="utf-8")


def _build_c(folder: Path, processes: int | None) -> str | None:
    """Build the C kernels' module in ``folder``: None, or why it could not be built.

    Each source is compiled by a compiler process of its own, up to ``processes`` (default: the
    machine's cores) at once, then linked; the module is loaded once before it is published,
    under a temporary name and renamed, its manifest last (as numba's modules are)."""
    import sysconfig
    import tempfile

    from fvvgraph.detector.matching.canonical import DEGENERATE_RATIO
    from fvvgraph.detector.matching.engine.screen_layout import PRUNED, SCREEN_CHUNK

    toolchain = _c_toolchain()
    if toolchain is None:
        return "no C compiler named by this Python (sysconfig CC)"
    cc, ldshared = toolchain
    # repr: the shortest decimal that reads back as the same double.
    defines = [f"-DFVV_CHUNK={SCREEN_CHUNK}", f"-DFVV_PRUNED={PRUNED!r}",
               f"-DFVV_DEGENERATE_RATIO={DEGENERATE_RATIO!r}", f"-DFVV_MODULE={_C_MODULE}"]
    includes = sorted({f"-I{sysconfig.get_paths()[key]}" for key in ("include", "platinclude")})
    shared = (sysconfig.get_config_var("CCSHARED") or "").split()  # position-independent code
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
        _c_constants(Path(tmp))
        jobs = []
        for source in (_C_SOURCES / name for name in _C_FILES):
            if source.name == "module.c":
                flags = ["-O1", *includes]
            else:
                contract = "fast" if source.name in _C_CONTRACT else "off"
                flags = [*_c_flags(), f"-ffp-contract={contract}", f"-I{tmp}"]
            jobs.append((source.name, [*cc, "-c", *flags, *shared, *defines, str(source), "-o",
                                       str(Path(tmp) / f"{source.stem}.o")]))
        objects = [command[-1] for _, command in jobs]
        output = Path(tmp) / f"{_C_MODULE}{suffix}"
        failure = _run_all(jobs, processes)
        if failure is None:
            failure = _run_all([("linking", [*ldshared, *objects, "-o", str(output), "-lm"])],
                               1)
        if failure is not None:
            return failure
        try:
            module = _import(output)  # a module that would not load fails the build
        except ImportError as exc:
            return f"{output.name} does not load: {exc}"
        final = folder / output.name
        os.replace(output, final)
        _LOADED[str(final)] = _LOADED.pop(str(output))  # loaded: the same file, renamed
    manifest = {"format": _FORMAT, "file": final.name, "compiler": [*cc, *_c_flags()],
                "kernels": {name: None for name in C_KERNELS if hasattr(module, name)}}
    _write_atomic(folder / f"{_C_MODULE}.json",
                  (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode())
    return None


def _run_all(commands: list[tuple[str, list[str]]], processes: int | None) -> str | None:
    """Run ``commands`` (what each does, its command line), up to ``processes`` (default: the
    cores) at once: None if each succeeded, else what the first that failed said."""
    import subprocess

    width = max(1, processes or os.cpu_count() or 1)
    running: list[tuple[str, list[str], Any]] = []
    failure = None
    pending = list(commands)
    while pending or running:
        while pending and len(running) < width and failure is None:
            what, command = pending.pop(0)
            try:
                running.append((what, command, subprocess.Popen(
                    command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT)))
            except OSError as exc:  # no such compiler: the others are let finish
                failure = f"{command[0]} ({what}): {exc.strerror or exc}"
        if not running:
            break
        what, command, child = running.pop(0)
        said, _ = child.communicate()
        if child.returncode != 0 and failure is None:
            lines = said.decode(errors="replace").strip().splitlines()
            errors = [line for line in lines if "error" in line.lower()] or lines
            failure = (f"{Path(command[0]).name} ({what}): status {child.returncode}: "
                       f"{errors[0] if errors else 'no message'}")
    return failure


_C_PARTS = ".c-parts"  # their folder in the key's folder
_C_PARTS_LIST = "objects.json"  # the object files' names, written last
_C_PARTS_MODULE = "_fvvgraph_kernels"  # the name they are compiled for


def _c_parts(cc: Any, folder: Path) -> list[str]:
    """The object files of the C parts pycc links into every module (numba's module init,
    helpers and runtime), compiled here unless another process of the build has (or is
    compiling them: waited for). About 0.9 s of a compiler each time on the reference
    machine, once a module before."""
    import shutil
    import tempfile

    where = folder / _C_PARTS
    listed = where / _C_PARTS_LIST
    with _build_lock(folder, ".c-parts.lock"):
        if not listed.is_file():
            macros = [(key, _C_PARTS_MODULE if key == "PYCC_MODULE_NAME" else value)
                      for key, value in cc._get_mixin_defines()]
            with tempfile.TemporaryDirectory(dir=folder, prefix=".c-parts-") as tmp:
                objects = cc._toolchain.compile_objects(
                    cc._get_mixin_sources(), tmp,
                    include_dirs=cc._toolchain.get_python_include_dirs(), macros=macros,
                    extra_cflags=cc._get_extra_cflags())
                where.mkdir(exist_ok=True)
                names = []
                for obj in objects:
                    names.append(Path(obj).name)
                    shutil.move(obj, where / names[-1])
            _write_atomic(listed, (json.dumps(names) + "\n").encode())
        names = json.loads(listed.read_text(encoding="utf-8"))
    return [str(where / name) for name in names]


def main(argv: Sequence[str]) -> int:
    """``python -m fvvgraph.detector.matching.engine._aot FOLDER KERNEL...``: build one module
    of those kernels in FOLDER (with ``--c-parts``, the C parts too, first); with
    ``--background 3`` first, build them as :func:`build` does, holding the folder's lock on
    descriptor 3 (:func:`build_in_background`)."""
    behind = bool(argv) and argv[0] == "--background"
    if behind:
        argv = argv[2:]  # the lock's descriptor: always _LOCK_FD
        _idle()  # before numba's import, the first of its work
    c_parts = bool(argv) and argv[0] == "--c-parts"
    if c_parts:
        argv = argv[1:]
    # numba checks on its first compile whether scipy's BLAS is there, for np.dot and the
    # like: importing scipy.linalg cost a build process 0.2 to 0.45 s, and no kernel calls
    # BLAS (marked absent for this process only: numba then leaves those functions untyped).
    sys.modules.setdefault("scipy.linalg", None)  # type: ignore[arg-type]
    from fvvgraph.detector.matching.engine._compile import KERNEL_SIGNATURES

    if len(argv) < (1 if c_parts else 2):
        sys.stderr.write("usage: python -m fvvgraph.detector.matching.engine._aot "
                         "[--background 3 | --c-parts] FOLDER KERNEL...\n")
        return 2
    folder, names = Path(argv[0]), list(argv[1:])
    unknown = [name for name in names if name not in KERNEL_SIGNATURES]
    if unknown:
        sys.stderr.write(f"unknown kernels {unknown}; expected among "
                         f"{sorted(KERNEL_SIGNATURES)}\n")
        return 2
    if behind:
        return _build_behind(folder, names)
    folder.mkdir(parents=True, exist_ok=True)
    if c_parts:
        _c_parts(_pycc(_C_PARTS_MODULE), folder)
    if names:
        _compile_module(folder, names)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
