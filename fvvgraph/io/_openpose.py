"""Parsing OpenPose JSON files of one camera folder (private helper of :mod:`.keypoints`)."""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvvgraph._io import read_json
from fvvgraph.errors import input_error
from fvvgraph.skeleton import BODY_25, COCO_17, HALPE_26, SkeletonLayout, get_layout

__all__: list[str] = []  # private

log = logging.getLogger("fvvgraph.io.keypoints")

#: Layouts guessed from the keypoint count when the caller names none (25 is ambiguous:
#: BODY_25 and BODY_25B both have 25, so BODY_25 is assumed and said so in the log).
_BY_COUNT = {17: COCO_17, 25: BODY_25, 26: HALPE_26}
_VERSIONS = (1.0, 1.1, 1.2, 1.3)
_DIGITS = re.compile(r"\d+")


@dataclass
class CameraPeople:
    """Everyone detected in one camera folder.

    ``frame_numbers (F,) int`` sorted; ``people[f]`` is ``(P_f, J, 3)`` (x, y px; confidence),
    ``paths[f]`` the file of frame ``f``; ``n_values`` the keypoint count per person (3 x J),
    0 when nobody was detected anywhere.
    """

    folder: Path
    frame_numbers: np.ndarray
    paths: list[Path]
    people: list[np.ndarray]
    n_values: int


def frame_number(path: Path) -> int | None:
    """The last run of digits in a keypoint file's name (``cam01.0012.json`` → 12)."""
    name = path.name[: -len(".json")] if path.name.lower().endswith(".json") else path.stem
    runs = _DIGITS.findall(name)
    return int(runs[-1]) if runs else None


def list_frames(folder: Path) -> list[tuple[int, Path]]:
    """``(frame number, path)`` of every ``*.json`` in ``folder``, sorted by frame number."""
    if not folder.is_dir():
        raise input_error(folder, "keypoint folder not found")
    by_number: dict[int, Path] = {}
    for path in sorted(folder.iterdir()):
        if path.name.startswith(".") or path.suffix.lower() != ".json" or not path.is_file():
            continue
        number = frame_number(path)
        if number is None:
            raise input_error(path, "file name holds no frame number (expected digits, "
                              "e.g. cam01.0012.json or x_000000000012_keypoints.json)")
        if number in by_number:
            raise input_error(
                folder, f"frame {number} appears twice: {by_number[number].name} and {path.name}"
            )
        by_number[number] = path
    if not by_number:
        raise input_error(folder, "no OpenPose *.json keypoint files in this folder")
    return sorted(by_number.items())


def _people_of(path: Path) -> list[tuple[str, np.ndarray]]:
    """``(field name, flat keypoints)`` of each person in one file (people with none skipped)."""
    doc = read_json(path)
    if not isinstance(doc, dict):
        raise input_error(path, f"expected a JSON object with 'people', got {type(doc).__name__}")
    version = doc.get("version")
    if version is not None and (
        isinstance(version, bool) or not isinstance(version, int | float)
        or not any(abs(float(version) - v) < 1e-6 for v in _VERSIONS)
    ):
        raise input_error(path, f"'version' must be one of {list(_VERSIONS)}, got {version!r}")
    people = doc.get("people")
    if not isinstance(people, list):
        what = "is missing" if people is None else f"must be a list, got {type(people).__name__}"
        raise input_error(path, f"'people' {what}")
    out = []
    for i, person in enumerate(people):
        key = "pose_keypoints_2d" if isinstance(person, dict) and (
            "pose_keypoints_2d" in person or "pose_keypoints" not in person) else "pose_keypoints"
        where = f"'people[{i}].{key}'"
        if not isinstance(person, dict) or key not in person:
            raise input_error(path, f"{where} is missing")
        values = person[key]
        try:
            flat = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise input_error(path, f"{where} must be a flat list of numbers") from exc
        if flat.ndim != 1:
            raise input_error(
                path, f"{where} must be a flat list of numbers, got shape {flat.shape}"
            )
        if flat.size == 0:
            continue  # OpenPose writes [] when only faces or hands were detected
        if not np.isfinite(flat).all():
            raise input_error(path, f"{where} contains non-finite values")
        out.append((key, flat))
    return out


def _count_message(n: int, layout: SkeletonLayout | None) -> str:
    if layout is not None:
        J = layout.n_joints
        return f"expected {3 * J} values ({J} keypoints x 3) for layout {layout.name}, got {n}"
    counts = ", ".join(f"{3 * j} ({guess.name})" for j, guess in _BY_COUNT.items())
    return f"expected {counts} values, got {n}; pass the layout for other detectors"


def read_camera_people(
    folder: Path,
    layout: SkeletonLayout | None,
    expected_values: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> CameraPeople:
    """Read every frame of a camera folder, checking keypoint counts (see module doc).

    With ``layout`` every person must have ``3 * J`` values; without one, the first person found
    fixes the count (17, 25 or 26 keypoints, or ``expected_values``) and every other must agree.
    """
    frames = list_frames(folder)
    if layout is not None:
        expected_values = 3 * layout.n_joints
    n_values = expected_values or 0
    first: Path | None = None
    raw: list[list[np.ndarray]] = []
    for _number, path in frames:
        people = _people_of(path)
        for i, (key, flat) in enumerate(people):
            where = f"'people[{i}].{key}'"
            if n_values and flat.size != n_values:
                if layout is not None:
                    msg = _count_message(flat.size, layout)
                else:
                    J = n_values // 3
                    seen = f"as in {first.name}" if first is not None else "as asked"
                    msg = f"expected {n_values} values ({J} keypoints x 3) {seen}, got {flat.size}"
                raise input_error(path, f"{where}: {msg}")
            if not n_values:
                if flat.size % 3 or flat.size // 3 not in _BY_COUNT:
                    raise input_error(path, f"{where}: {_count_message(flat.size, None)}")
                n_values, first = flat.size, path
        raw.append([flat for _, flat in people])
        if progress is not None:
            progress(1)
    J = n_values // 3
    stacked = [
        np.stack([p.reshape(J, 3) for p in people]) if people else np.zeros((0, J, 3))
        for people in raw
    ]
    for arr in stacked:
        # OpenPose marks a keypoint it did not find by c = 0 (and x = y = 0)
        arr[arr[..., 2] <= 0] = 0.0
    return CameraPeople(
        folder=folder,
        frame_numbers=np.array([n for n, _ in frames], dtype=np.int64),
        paths=[p for _, p in frames],
        people=stacked,
        n_values=n_values,
    )


def resolve_layout(
    layout: str | SkeletonLayout | None, n_values: int, source: Path,
    people: list[np.ndarray] | None = None,
) -> SkeletonLayout:
    """The layout to use: the caller's, or guessed from the count (25 → BODY_25, logged)."""
    if isinstance(layout, SkeletonLayout):
        return layout
    if layout is not None:
        return get_layout(layout)
    if n_values == 0:
        raise input_error(source, "nobody is detected in any file, so the layout cannot be "
                          "guessed; pass layout (e.g. 'BODY_25')")
    guess = _BY_COUNT[n_values // 3]
    if guess is BODY_25:
        hint = ""
        if people is not None and _looks_like_body25b(people):
            hint = ("; but keypoints 1 and 8 are not the shoulders' and hips' midpoints as in "
                    "BODY_25: these look like BODY_25B (pass layout='BODY_25B')")
        (log.warning if hint else log.info)(
            "%s: 25 keypoints per person, assuming layout BODY_25 (BODY_25B also has 25)%s",
            source, hint,
        )
    return guess


def _looks_like_body25b(people: list[np.ndarray]) -> bool:
    """Whether 25-keypoint people break BODY_25's midpoints (so are probably BODY_25B).

    BODY_25's Neck (1) and MidHip (8) sit between the shoulders (2, 5) and the hips (9, 12); in
    BODY_25B those indices are an eye, an eye and a shoulder, an elbow, a wrist and a hip. On the
    Pose2Sim demo (BODY_25B) the median miss is 7% of the body size; BODY_25 misses by ~1-2%.
    """
    misses = []
    for arr in people:
        for p in arr:
            ok = p[:, 2] > 0
            if ok.sum() < 3:
                continue
            xy = p[ok, :2]
            size = float(np.hypot(*(xy.max(axis=0) - xy.min(axis=0))))
            for mid, a, b in ((1, 2, 5), (8, 9, 12)):
                if size > 0 and (p[[mid, a, b], 2] > 0).all():
                    misses.append(np.linalg.norm(p[mid, :2] - 0.5 * (p[a, :2] + p[b, :2])) / size)
    return bool(misses) and float(np.median(misses)) > 0.045
