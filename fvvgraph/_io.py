"""Atomic, versioned file I/O shared by every stage (JSON and ``.npz``; never pickle)."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import logging
import math
import os
import struct
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from fvvgraph.conventions import FORMAT_PREFIX
from fvvgraph.errors import FormatVersionError, InputError, input_error

__all__ = [
    "MAX_JSON_DEPTH",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "cache_dir",
    "check_format",
    "checked_int",
    "checked_number",
    "exclusive_lock",
    "load_npz",
    "parse_json",
    "read_json",
    "read_versioned_json",
    "relative_posix",
    "save_npz",
    "sha256_file",
    "write_json",
]

PathLike = str | os.PathLike[str]
log = logging.getLogger(__name__)


@functools.cache
def _umask() -> int:
    # os.umask can only be read by setting it; do that once, before any writer threads exist.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: PathLike, *, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    On any exception the temporary file is removed and ``path`` is left as it was, so a reader
    never sees a half-written file. The parent folder is created if needed; an unwritable
    location raises :class:`InputError` naming it.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.name}.", suffix=suffix or target.suffix or ".tmp", dir=target.parent
        )
    except OSError as exc:
        raise input_error(target, f"cannot write here ({exc.strerror or exc})") from exc
    os.close(fd)
    # mkstemp makes the file private (0600); give it the mode a plain open() would.
    os.chmod(tmp_name, 0o666 & ~_umask())
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def exclusive_lock(path: PathLike, *, holder: str) -> Iterator[None]:
    """Hold an exclusive lock on the file ``path`` (created if missing) while the block runs.

    A second process asking for the same lock waits until the first releases it, saying once
    (at INFO) that it waits for ``holder``. The lock is the operating system's (``flock``, or
    ``msvcrt.locking`` on Windows), so it is released when its holder exits or dies: a crashed
    writer never leaves the folder locked. Advisory: it excludes only code that takes it too.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        handle = open(target, "a+b")  # noqa: SIM115 (held open across the yield)
    except OSError as err:
        raise input_error(target, f"cannot be opened for locking ({err.strerror})") from err
    with handle:
        if os.name == "nt":
            import msvcrt

            def acquire(wait: bool) -> bool:
                handle.seek(0)
                try:
                    msvcrt.locking(handle.fileno(), msvcrt.LK_NBLCK, 1)  # type: ignore[attr-defined]
                except OSError:
                    if not wait:
                        return False
                    while True:  # LK_LOCK itself gives up after ten tries
                        try:
                            msvcrt.locking(handle.fileno(), msvcrt.LK_LOCK, 1)  # type: ignore[attr-defined]
                            return True
                        except OSError:
                            continue
                return True

            def release() -> None:
                handle.seek(0)
                msvcrt.locking(handle.fileno(), msvcrt.LK_UNLCK, 1)  # type: ignore[attr-defined]
        else:
            import fcntl

            def acquire(wait: bool) -> bool:
                try:
                    fcntl.flock(handle.fileno(), fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
                except BlockingIOError:
                    return False
                return True

            def release() -> None:
                fcntl.flock(handle.fileno(), fcntl.LOCK_UN)

        if not acquire(wait=False):
            log.info("%s: waiting for %s to finish", target.parent, holder)
            acquire(wait=True)
        try:
            yield
        finally:
            release()


def atomic_write_bytes(path: PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically and return the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def relative_posix(path: PathLike, folder: PathLike) -> str:
    """``path`` as a file in ``folder`` names it: relative, with forward slashes.

    Both are resolved first (symlinks followed), so the relative path leads to the same file
    from the folder's real place whichever way either was named. A path on another drive
    (Windows) has no relative form and is kept absolute.
    """
    target = Path(path).resolve()
    try:
        return Path(os.path.relpath(target, Path(folder).resolve())).as_posix()
    except ValueError:
        return target.as_posix()


def sha256_file(path: PathLike) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return value.as_posix()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def write_json(path: PathLike, document: Mapping[str, Any], *, indent: int | None = 1) -> Path:
    """Write a JSON document atomically (NaN is refused: JSON has no NaN; use ``null``)."""
    text = json.dumps(document, indent=indent, default=_json_default, allow_nan=False)
    return atomic_write_text(path, text + "\n")


def write_json_columns(path: PathLike, document: Mapping[str, Any], key: str,
                       columns: Mapping[str, np.ndarray]) -> Path:
    """Write ``document`` with ``document[key] = columns`` atomically, one column a line.

    The same JSON as :func:`write_json` would write (numbers as Python prints them: the
    shortest text that reads back the same double), without the JSON encoder's cost per element:
    match files hold hundreds of thousands. Non-finite numbers are refused.
    """
    head = json.dumps({k: v for k, v in document.items() if k != key}, indent=1,
                      default=_json_default, allow_nan=False)
    lines = []
    for name, values in columns.items():
        array = np.asarray(values)
        if array.dtype.kind == "f" and not np.isfinite(array).all():
            raise ValueError(f"{key}.{name}: JSON has no NaN or infinity")
        # The list's own repr formats every element in C (floats as repr: the shortest text
        # that reads back the same double); ", " occurs in no number.
        text = repr(array.tolist())[1:-1].replace(", ", ",")
        lines.append(f"  {json.dumps(str(name))}: [{text}]")
    body = ",\n".join(lines)
    inner = f"{{\n{body}\n }}" if lines else "{}"
    return atomic_write_text(path, f"{head[:-2]},\n {json.dumps(key)}: {inner}\n}}\n")


#: How deeply a JSON document read by fvvgraph may nest (its own files nest 6 deep at most).
MAX_JSON_DEPTH = 64
#: Integers a file may hold where a count, a frame or an index belongs: what int64 holds.
_INT_RANGE = (-(2**63), 2**63 - 1)


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON (JSON has no NaN or infinity)")


def _depth(text: str) -> int:
    """How deeply ``text``'s JSON arrays and objects nest: brackets counted at numpy's speed,
    then, only if that count is over the limit (a bracket inside a string counts there too),
    again outside strings."""
    raw = np.frombuffer(text.encode("utf-8", errors="replace"), dtype=np.uint8)
    step = (np.isin(raw, (0x5B, 0x7B)).astype(np.int64)
            - np.isin(raw, (0x5D, 0x7D)).astype(np.int64))
    if not raw.size or int(np.cumsum(step).max()) <= MAX_JSON_DEPTH:
        return 0
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def parse_json(text: str, source: PathLike, what: str = "JSON") -> Any:
    """Parse JSON text from ``source``: malformed text, ``NaN``/``Infinity`` (not JSON) and
    nesting deeper than :data:`MAX_JSON_DEPTH` raise :class:`InputError` naming the source."""
    deepest = _depth(text)
    if deepest > MAX_JSON_DEPTH:
        raise input_error(source, f"not valid {what}: nested {deepest} deep, more than "
                          f"{MAX_JSON_DEPTH}")
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise input_error(
            source, f"not valid {what} (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from exc
    except (ValueError, RecursionError) as exc:
        raise input_error(source, f"not valid {what} ({exc})") from exc


def read_json(path: PathLike) -> Any:
    """Read a JSON file; a missing, unreadable or malformed file (see :func:`parse_json`)
    raises :class:`InputError`."""
    p = Path(path)
    return parse_json(_read_text(p), p)


def checked_int(value: Any, source: PathLike | None, field: str, *, low: int = 0,
                high: int = _INT_RANGE[1]) -> int:
    """``value`` if it is an integer (not a bool) in ``[low, high]``, else the
    :class:`InputError` naming ``source``, ``field`` and the range (a count, frame or index
    read from a file: it must fit where it goes)."""
    if isinstance(value, np.integer):
        value = int(value)
    elif isinstance(value, float | np.floating) and float(value).is_integer():
        value = int(value)  # 2.0 is an integer, as JSON Schema has it
    if type(value) is not int or not low <= value <= high:
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise input_error(source, f"expected an integer in [{low}, {high}], got {shown}",
                          field=field)
    return value


def checked_number(value: Any, source: PathLike | None, field: str, *,
                   positive: bool = False) -> float:
    """``value`` as a float if it is a finite number (``> 0`` with ``positive``), else the
    :class:`InputError` naming ``source`` and ``field``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise input_error(source, f"expected a number, got {value!r}", field=field)
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number) or (positive and number <= 0):
        raise input_error(source, f"expected a {'positive' if positive else 'finite'} number, "
                          f"got {value!r}"[:120], field=field)
    return number


def _read_text(p: Path) -> str:
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise input_error(p, "file not found") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise input_error(p, f"cannot read as UTF-8 text ({exc})") from exc


def cache_dir() -> Path:
    """fvvgraph's cache folder: ``$FVVGRAPH_CACHE`` or ``~/.cache/fvvgraph``."""
    return Path(os.environ.get("FVVGRAPH_CACHE", Path.home() / ".cache" / "fvvgraph"))


def read_toml(path: PathLike) -> dict[str, Any]:
    """Read a TOML file; a missing, unreadable or malformed file raises :class:`InputError`."""
    import tomllib  # here: its import compiles regular expressions every command would pay

    p = Path(path)
    text = _read_text(p)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise input_error(p, f"not valid TOML ({exc})") from exc
    except RecursionError:  # tomllib parses nested arrays and tables by recursion
        raise input_error(p, "not valid TOML: nested too deeply") from None


def check_format(
    document: Any, source: PathLike, kind: str, versions: tuple[int, ...] = (1,)
) -> None:
    """Check that ``document`` is ``{"format": "fvvgraph.<kind>", "version": v}`` with v known."""
    expected = FORMAT_PREFIX + kind
    if not isinstance(document, Mapping):
        raise input_error(source, f"expected a JSON object of format '{expected}'")
    fmt = document.get("format")
    if fmt != expected:
        raise FormatVersionError(f"{source}: 'format': expected '{expected}', got {fmt!r}")
    version = document.get("version")
    if version not in versions:
        known = ", ".join(str(v) for v in versions)
        raise FormatVersionError(
            f"{source}: 'version': this fvvgraph reads version {known} of '{expected}', "
            f"got {version!r}"
        )


def read_versioned_json(path: PathLike, kind: str, versions: tuple[int, ...] = (1,)) -> Any:
    """Read a JSON file written by fvvgraph and check its format and version."""
    document = read_json(path)
    check_format(document, path, kind, versions)
    return document


def save_npz(path: PathLike, arrays: Mapping[str, np.ndarray], *, compress: bool = True) -> Path:
    """Write arrays to an ``.npz`` atomically (object arrays are refused).

    ``compress=False`` stores them as they are: for working stores written and read often (the
    on-set match library), where zlib would cost more time than the disk space is worth.
    """
    for key, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise TypeError(f"{key}: object arrays would need pickle")
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        named: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
        (np.savez_compressed if compress else np.savez)(fh, **named)
    return Path(path)


def load_npz(path: PathLike, *, mmap: bool = False) -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` file, refusing pickled content.

    ``mmap=True`` maps the large arrays of an uncompressed ``.npz`` (``save_npz(...,
    compress=False)``) read-only from the file instead of copying them into memory, so that a
    working store read at every start (the on-set library's takes and features) costs no reading
    until the pages are used. The zip's CRC of a mapped array is not checked then (the file is
    not read); compressed members and small arrays are read as usual.
    """
    p = Path(path)
    try:
        if mmap:
            return _map_npz(p)
        with np.load(p, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except FileNotFoundError as exc:
        raise input_error(p, "file not found") from exc
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise input_error(p, f"not a readable .npz file ({exc})") from exc


#: Arrays at least this large are mapped by ``load_npz(..., mmap=True)``; smaller ones are read.
_MAP_BYTES = 1 << 16


def _map_npz(p: Path) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    with zipfile.ZipFile(p) as zf, open(p, "rb") as fh:
        for info in zf.infolist():
            key = info.filename.removesuffix(".npy")
            if info.compress_type != zipfile.ZIP_STORED:
                with zf.open(info) as member:
                    out[key] = np.lib.format.read_array(member, allow_pickle=False)
                continue
            # The member's bytes follow its local header (30 bytes, its name and extra field).
            fh.seek(info.header_offset)
            local = fh.read(30)
            if len(local) != 30 or local[:4] != b"PK\x03\x04":
                raise ValueError(f"member {info.filename!r}: bad local header")
            name_len, extra_len = struct.unpack("<HH", local[26:30])
            fh.seek(info.header_offset + 30 + name_len + extra_len)
            version = np.lib.format.read_magic(fh)
            shape, fortran, dtype = (np.lib.format.read_array_header_1_0(fh) if version == (1, 0)
                                     else np.lib.format.read_array_header_2_0(fh))
            if dtype.hasobject:
                raise ValueError(f"member {info.filename!r}: object arrays would need pickle")
            count = math.prod(shape)
            nbytes = count * dtype.itemsize
            if nbytes < _MAP_BYTES:
                data = fh.read(nbytes)
                if len(data) != nbytes:
                    raise ValueError(f"member {info.filename!r}: truncated")
                array = np.frombuffer(data, dtype=dtype, count=count).reshape(
                    shape, order="F" if fortran else "C").copy()
            else:
                array = np.asarray(np.memmap(p, dtype=dtype, mode="r", offset=fh.tell(),
                                             shape=shape, order="F" if fortran else "C"))
            out[key] = array
    return out


def open_text(path: PathLike, opener: Callable[..., IO[str]] = open) -> IO[str]:
    """Open a text file for reading, turning a missing file into :class:`InputError`."""
    try:
        return opener(path, encoding="utf-8")
    except FileNotFoundError as exc:
        raise input_error(path, "file not found") from exc
    except OSError as exc:
        raise InputError(f"{path}: cannot open ({exc.strerror or exc})") from exc
