"""Camera calibration files: Pose2Sim/anipose TOML and OpenCV FileStorage YAML/XML.

:func:`read_calibration` picks the reader from the file suffix:

``.toml``
    Pose2Sim / anipose: one table per camera with ``name``, ``size = [w, h]``, ``matrix`` (3x3),
    ``distortions`` (4 or 5), ``rotation`` (Rodrigues 3-vector, or a 3x3 matrix), ``translation``
    (metres) and ``fisheye``. Tables without a ``matrix`` (``[metadata]``) are skipped.
``.yml`` / ``.yaml`` / ``.xml``
    OpenCV FileStorage (``%YAML:1.0`` header, ``!!opencv-matrix`` nodes; XML ``type_id``
    attributes). Three layouts are understood:

    * *flat, several cameras*: a ``names`` list and keys ``K_<name>``, ``dist_<name>``,
      ``Rot_<name>`` (3x3) or ``R_<name>`` (3x3 or Rodrigues), ``T_<name>``, optional
      ``W_<name>``/``H_<name>``; EasyMocap's ``intri.yml`` + ``extri.yml`` pair is read together
      when either file (or their folder) is given;
    * *nested*: one mapping per camera, keyed by camera name, holding the fields below;
    * *single camera*: the fields at the top level, the camera named after the file stem.

    Field names accepted: ``K``/``camera_matrix``/``cameraMatrix``/``matrix``;
    ``dist``/``D``/``distortion_coefficients``/``distCoeffs``/``distortions``;
    ``R``/``Rot``/``rotation``/``rvec``; ``T``/``t``/``tvec``/``translation`` (metres, as
    EasyMocap and Pose2Sim write them); ``image_width``+``image_height``, ``W``+``H`` or ``size``.
    A camera without extrinsics sits at the world origin (``R = I``, ``t = 0``).

Only the pinhole model is supported: ``fisheye = true`` is refused rather than mis-projected.
"""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import atomic_write_text, read_toml
from fvvgraph.cameras import Camera, CameraSet, matrix_to_rodrigues, rodrigues_to_matrix
from fvvgraph.errors import InputError, input_error
from fvvgraph.io._filestorage import read_filestorage

__all__ = ["CALIBRATION_SUFFIXES", "read_calibration", "write_calibration_toml"]

log = logging.getLogger(__name__)

#: File suffixes :func:`read_calibration` reads.
CALIBRATION_SUFFIXES = (".toml", ".yml", ".yaml", ".xml")

_K_KEYS = ("K", "camera_matrix", "cameraMatrix", "matrix", "intrinsic")
_DIST_KEYS = ("dist", "D", "distortion_coefficients", "distCoeffs", "distortions")
_R_KEYS = ("Rot", "R", "rotation", "rvec")
_T_KEYS = ("T", "t", "tvec", "translation")

PathLike = str | os.PathLike[str]


def read_calibration(path: PathLike) -> CameraSet:
    """Read the cameras of a calibration file.

    Parameters
    ----------
    path : path
        A ``.toml`` (Pose2Sim/anipose), ``.yml``/``.yaml``/``.xml`` (OpenCV FileStorage) file, or
        a folder holding EasyMocap's ``intri.yml`` and ``extri.yml``.

    Returns
    -------
    CameraSet
        The cameras in file order; ``source`` is the path.

    Raises
    ------
    InputError
        Unreadable file or a bad field, naming the file, the camera and the field
        (``calib.toml: camera 'cam_02': 'matrix' must be 3x3, got 3x2``).
    """
    p = Path(path)
    if p.is_dir():
        intri = _first_existing(p, ("intri.yml", "intri.yaml", "intri.xml"))
        if intri is None:
            raise input_error(p, "folder holds no intri.yml; pass a calibration file instead")
        p = intri
    suffix = p.suffix.lower()
    if suffix not in CALIBRATION_SUFFIXES:
        raise input_error(
            p, f"unknown calibration file type {p.suffix!r}; expected one of "
            f"{', '.join(CALIBRATION_SUFFIXES)}"
        )
    if not p.is_file():
        raise input_error(p, "file not found")
    if suffix == ".toml":
        cameras = _read_toml(p)
        return CameraSet(cameras, source=str(p))
    source = str(p)
    document = read_filestorage(p)
    partner = _easymocap_partner(p)
    if partner is not None:
        source = f"{p} + {partner.name}"
        document = {**read_filestorage(partner), **document}
    return CameraSet(_cameras_from_filestorage(document, p), source=source)


def write_calibration_toml(path: PathLike, cameras: Iterable[Camera]) -> Path:
    """Write cameras as a Pose2Sim calibration TOML, atomically.

    Parameters
    ----------
    path : path
        Output file (``calibration.toml``).
    cameras : iterable of Camera, or a CameraSet
        Written in the given order, one ``[<name>]`` table each, then ``[metadata]``.
        Rotations are written as Rodrigues vectors, translations in metres.
    """
    cams = list(cameras.values()) if isinstance(cameras, Mapping) else list(cameras)
    if not cams:
        raise input_error(path, "no cameras to write")
    lines: list[str] = []
    for cam in cams:
        dist = cam.dist if cam.dist[4] != 0 else cam.dist[:4]
        lines += [
            f"[{_toml_key(cam.name)}]",
            f"name = {_toml_string(cam.name)}",
            f"size = [ {_num(cam.size[0])}, {_num(cam.size[1])}]",
            "matrix = [ " + ", ".join(_vector(row) for row in cam.K) + "]",
            f"distortions = {_vector(dist)}",
            f"rotation = {_vector(matrix_to_rodrigues(cam.R))}",
            f"translation = {_vector(cam.t)}",
            "fisheye = false",
            "",
        ]
    lines += ["[metadata]", "adjusted = false", "error = 0.0", ""]
    return atomic_write_text(path, "\n".join(lines))


# --------------------------------------------------------------------------------------- TOML


def _read_toml(path: Path) -> list[Camera]:
    document = read_toml(path)
    cameras = []
    for section, table in document.items():
        if not isinstance(table, dict) or section == "metadata" or "matrix" not in table:
            continue
        name = str(table.get("name", section))
        where = f"camera '{name}'"
        if table.get("fisheye", False):
            raise input_error(
                path, "'fisheye' must be false (only pinhole cameras are supported), got true",
                field=where,
            )
        for key in ("size", "distortions", "rotation", "translation"):
            if key not in table:
                raise input_error(path, f"'{key}' is missing", field=where)
        cameras.append(_camera(
            path, name, K=table["matrix"], dist=table["distortions"], R=table["rotation"],
            t=table["translation"], size=table["size"],
            fields=("matrix", "distortions", "rotation", "translation", "size"),
        ))
    if not cameras:
        raise input_error(path, "no camera tables (with a 'matrix') found")
    return cameras


def _toml_key(name: str) -> str:
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else _toml_string(name)


def _toml_string(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def _num(value: float) -> str:
    # repr round-trips a float exactly and is valid TOML for finite values
    return repr(float(value))


def _vector(values: Iterable[float]) -> str:
    return "[ " + ", ".join(_num(v) for v in values) + "]"


# ------------------------------------------------------------------------- shared validation


def _as_array(path: Path, value: Any, field: tuple[str, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise input_error(path, f"{field[1]} must be numbers, got {value!r}",
                          field=field[0]) from exc
    if not np.isfinite(arr).all():
        raise input_error(path, f"{field[1]} contains non-finite values", field=field[0])
    return arr


def _shape(arr: np.ndarray) -> str:
    return "x".join(str(n) for n in arr.shape) if arr.ndim else "a scalar"


def _camera(
    path: Path, name: str, *, K: Any, dist: Any, R: Any, t: Any, size: Any,
    fields: tuple[str, str, str, str, str],
) -> Camera:
    """Validate raw fields (numbers, shapes) and build a :class:`Camera`, naming file and field."""
    where = f"camera '{name}'"
    kf, df, rf, tf, sf = (f"'{f}'" for f in fields)
    K_arr = _as_array(path, K, (where, kf))
    if K_arr.shape != (3, 3):
        raise input_error(path, f"{kf} must be 3x3, got {_shape(K_arr)}", field=where)
    d_arr = _as_array(path, [] if dist is None else dist, (where, df)).reshape(-1)
    if d_arr.size not in (0, 4, 5):
        raise input_error(path, f"{df} must have 4 or 5 values, got {d_arr.size}", field=where)
    if R is None:
        R_arr = np.eye(3)
    else:
        R_arr = _as_array(path, R, (where, rf))
        if R_arr.size == 3:
            R_arr = rodrigues_to_matrix(R_arr.reshape(3))
        elif R_arr.shape != (3, 3):
            raise input_error(
                path, f"{rf} must be a Rodrigues 3-vector or 3x3, got {_shape(R_arr)}", field=where,
            )
    t_arr = np.zeros(3) if t is None else _as_array(path, t, (where, tf)).reshape(-1)
    if t_arr.shape != (3,):
        raise input_error(path, f"{tf} must have 3 values, got {t_arr.size}", field=where)
    if size is None:
        wh = (0, 0)
    else:
        s_arr = _as_array(path, size, (where, sf)).reshape(-1)
        if s_arr.shape != (2,) or (s_arr < 0).any() or (s_arr != np.round(s_arr)).any():
            raise input_error(
                path, f"{sf} must be [width, height] in whole pixels, got {size!r}", field=where
            )
        wh = (int(s_arr[0]), int(s_arr[1]))
    try:
        return Camera(name=name, K=K_arr, R=R_arr, t=t_arr, dist=d_arr, size=wh)
    except InputError as exc:  # e.g. a matrix that is not a rotation
        raise InputError(f"{path}: {exc}") from exc


# ------------------------------------------------------------------- OpenCV FileStorage


def _first_existing(folder: Path, names: Iterable[str]) -> Path | None:
    for name in names:
        if (folder / name).is_file():
            return folder / name
    return None


def _easymocap_partner(path: Path) -> Path | None:
    """``extri.yml`` beside ``intri.yml`` (or the reverse): EasyMocap splits one calibration."""
    stem = path.stem.lower()
    other = {"intri": "extri", "extri": "intri"}.get(stem)
    if other is None:
        return None
    return _first_existing(path.parent, (f"{other}{path.suffix}", f"{other}.yml", f"{other}.yaml"))


def _pick(fields: Mapping[str, Any], keys: Iterable[str], suffix: str = "") -> tuple[str, Any]:
    for key in keys:
        if key + suffix in fields:
            return key + suffix, fields[key + suffix]
    return "", None


def _size_of(fields: Mapping[str, Any], suffix: str = "") -> Any:
    for w, h in (("image_width", "image_height"), ("W", "H"), ("width", "height")):
        if w + suffix in fields and h + suffix in fields:
            return [fields[w + suffix], fields[h + suffix]]
    return _pick(fields, ("size", "imageSize", "image_size"), suffix)[1]


def _fs_camera(path: Path, fields: Mapping[str, Any], name: str, suffix: str) -> Camera:
    k_key, K = _pick(fields, _K_KEYS, suffix)
    if K is None:
        wanted = "/".join(k + suffix for k in _K_KEYS[:3])
        raise input_error(
            path, f"no intrinsics: expected one of {wanted}", field=f"camera '{name}'"
        )
    d_key, dist = _pick(fields, _DIST_KEYS, suffix)
    # EasyMocap writes both Rot_ (3x3) and R_ (Rodrigues); _R_KEYS prefers Rot
    r_key, R = _pick(fields, _R_KEYS, suffix)
    t_key, t = _pick(fields, _T_KEYS, suffix)
    if (R is None) != (t is None):
        missing = _T_KEYS[0] if t is None else _R_KEYS[1]
        raise input_error(
            path, f"'{missing}{suffix}' is missing (rotation and translation come together)",
            field=f"camera '{name}'",
        )
    return _camera(
        path, name, K=K, dist=dist, R=R, t=t, size=_size_of(fields, suffix),
        fields=(k_key, d_key or "dist" + suffix, r_key or "R" + suffix, t_key or "T" + suffix,
                "size"),
    )


def _cameras_from_filestorage(document: Mapping[str, Any], path: Path) -> list[Camera]:
    if "names" in document:
        names = document["names"]
        if isinstance(names, str | int | float):  # one camera: XML gives a scalar
            names = [names]
        if not isinstance(names, list) or not names:
            raise input_error(path, f"'names' must be a list of camera names, got {names!r}")
        return [_fs_camera(path, document, str(n), f"_{n}") for n in names]
    nested = {
        k: v for k, v in document.items()
        if isinstance(v, Mapping) and _pick(v, _K_KEYS)[1] is not None
    }
    if nested:
        return [_fs_camera(path, fields, str(name), "") for name, fields in nested.items()]
    if _pick(document, _K_KEYS)[1] is not None:
        name = str(document.get("name", document.get("camera_name", path.stem)))
        return [_fs_camera(path, document, name, "")]
    raise input_error(
        path, f"no cameras found: expected a 'names' list, camera mappings or a top-level "
        f"'K'/'camera_matrix' (keys are {sorted(document)[:8]})"
    )
