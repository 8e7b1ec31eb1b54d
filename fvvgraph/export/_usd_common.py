"""Shared USD plumbing: lazy ``pxr`` import, stage metadata, atomic writes, validation."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.conventions import METRES_PER_UNIT, UP_AXIS
from fvvgraph.errors import FvvGraphError, input_error

__all__ = [
    "USD_FORMAT",
    "USD_VERSION",
    "gf_quats",
    "stage_metadata",
    "staged_output",
    "validate_stage",
]

#: ``format`` stated in every fvvgraph USD layer's ``customLayerData``.
USD_FORMAT = "fvvgraph.usd"
USD_VERSION = 1


def pxr() -> Any:
    """The ``pxr`` package (usd-core), imported on first use with a clear error if absent."""
    try:
        import pxr as module
        from pxr import Sdf, Usd, UsdGeom, UsdSkel  # noqa: F401 - load the submodules
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise FvvGraphError(
            f"USD export needs usd-core, which is not installed here ({exc}): "
            "pip install usd-core") from exc
    return module


def stage_metadata(stage: Any, *, fps: float, n_frames: int, default_prim: str,
                   kind: str, extra: Mapping[str, Any] | None = None) -> None:
    """State fvvgraph's conventions in a stage: Y up, metres, fps, time range, default prim.

    ``customLayerData`` gets ``format``, ``version`` and ``kind`` plus ``extra`` (values that are
    not strings or numbers are stored as JSON strings).
    """
    from pxr import UsdGeom

    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if UP_AXIS == "Y" else UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, METRES_PER_UNIT)
    stage.SetTimeCodesPerSecond(float(fps))
    stage.SetFramesPerSecond(float(fps))
    stage.SetStartTimeCode(0.0)
    stage.SetEndTimeCode(float(max(n_frames - 1, 0)))
    stage.SetDefaultPrim(stage.GetPrimAtPath(f"/{default_prim}"))
    data: dict[str, Any] = {"format": USD_FORMAT, "version": USD_VERSION, "kind": kind}
    for key, value in (extra or {}).items():
        ok = isinstance(value, str | int | float | bool)
        data[key] = value if ok else json.dumps(value)
    stage.GetRootLayer().customLayerData = data


def gf_quats(q_xyzw: np.ndarray) -> Any:
    """``(J, 4)`` quaternions ``(x, y, z, w)`` → ``Vt.QuatfArray``.

    This is the one place the package's ``(x, y, z, w)`` meets USD's ``Gf.Quatf(w, (x, y, z))``:
    GfQuatf stores its imaginary part first in memory, so ``FromNumpy`` of ``(x, y, z, w)`` rows
    builds ``Gf.Quatf(w, x, y, z)`` (checked by the tests).
    """
    from pxr import Vt

    return Vt.QuatfArray.FromNumpy(np.ascontiguousarray(q_xyzw, dtype=np.float32))


def validate_stage(stage: Any) -> list[str]:
    """Run every validator usd-core registers on ``stage``; the error messages (empty if none).

    Warnings and infos are not returned. Also accepts a path to a USD file.
    """
    from pxr import Usd, UsdValidation

    if not isinstance(stage, Usd.Stage):
        stage = Usd.Stage.Open(str(stage))
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    errors = context.Validate(stage)
    return [e.GetErrorAsString() for e in errors
            if e.GetType() == UsdValidation.ValidationErrorType.Error]


def _check_target(out: Path) -> None:
    parent = out.parent if out.parent != Path("") else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise input_error(out, f"cannot create the output folder ({exc.strerror or exc})") from exc
    if not os.access(parent, os.W_OK | os.X_OK):
        raise input_error(out, "cannot write here (permission denied)")


@contextlib.contextmanager
def staged_output(out: str | os.PathLike[str], *, folder: bool) -> Iterator[Path]:
    """Build an output (a file or a whole folder) in a temporary place, then move it into place.

    Yields the temporary path to write to (a folder, or a file path with ``out``'s suffix inside
    a temporary folder). On success it replaces ``out`` (an existing output is swapped out and
    removed only after the new one is in place); on any error nothing is left behind.
    """
    target = Path(out)
    _check_target(target)
    try:
        work = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent or "."))
    except OSError as exc:
        raise input_error(target, f"cannot write here ({exc.strerror or exc})") from exc
    try:
        if folder:
            built = work / target.name
            built.mkdir()
        else:
            built = work / ("staged" + target.suffix)
        yield built
        if target.exists() and target.is_dir() != folder:
            what = "a folder" if target.is_dir() else "a file"
            raise input_error(target, f"is {what}; expected {'a folder' if folder else 'a file'}")
        old = work / "previous"
        if target.exists():
            os.replace(target, old)
        try:
            os.replace(built, target)
        except OSError as exc:
            if old.exists():
                os.replace(old, target)
            raise input_error(target, f"cannot write here ({exc.strerror or exc})") from exc
    finally:
        shutil.rmtree(work, ignore_errors=True)
