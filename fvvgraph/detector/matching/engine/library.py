"""An on-set library: every take filmed so far, its per-frame features and its match points.

Adding a take computes only its new rows and columns — the new take against every stored take
and against itself — reusing the stored features, and streams the new match points to disk::

    LIBRARY/
      library.json              format fvvgraph.library v1: parameters, clips (the commit point)
      clips/0003.npz            each take as a clip file (fvvgraph.clip v1)
      features/0003.npz         its features (format fvvgraph.features v2; since pivots were
                                added also the engine's pivot radii for the library's window)
      matches/0003.npz          match points of the pairs (a, 3), a <= 3 (fvvgraph.library-matches)

Files are written atomically, ``library.json`` last: an add that fails or dies at any point
leaves the library as it was before it. Writers share a folder safely: creating the library and
each add hold the folder's lock file (``.lock``) from reading ``library.json`` to committing it, so
two operators (or an operator and a background job) adding at once both land, one after the other,
the later one waiting. Readers take no lock: ``library.json`` names only files already complete. A
:class:`MatchLibrary` holds the takes and features it stored or read (about 1.4 KB a frame with 22
joints), so that the next add reads only takes it does not hold yet, and re-reads ``library.json``
under the lock to see takes another process added since. The threshold must be absolute
(``"1.2"`` metres or ``"45mm"``): a quantile over all pairs would change with every take, so that
nothing filmed before could be kept. :meth:`MatchLibrary.matchset` equals
:func:`~fvvgraph.detector.matching.matchpoints.find_match_points` over all the takes in the order
they were added.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import check_format, exclusive_lock, load_npz, read_json, save_npz, write_json
from fvvgraph.clip import Clip, load_clip, save_clip
from fvvgraph.detector.matching.engine.bounds import PIVOT, pivot_features
from fvvgraph.detector.matching.engine.features import FrameFeatures, frame_features
from fvvgraph.detector.matching.engine.search import run_engine
from fvvgraph.detector.matching.matchpoints import Threshold
from fvvgraph.detector.presets import Preset, get_preset
from fvvgraph.errors import FormatVersionError, InputError, input_error
from fvvgraph.io.matchfile import (
    MATCH_COLUMNS,
    BestMatch,
    ColumnFile,
    MatchedClip,
    MatchSet,
    PairSummary,
    read_column_file,
)

__all__ = ["LIBRARY_FORMAT", "LIBRARY_VERSION", "MatchLibrary"]

LIBRARY_FORMAT = "fvvgraph.library"
# Version 2: canonical coordinates and scores (the same on every machine); a version 1
# library's stored matches were decided on CPU-dependent scores and cannot be extended.
LIBRARY_VERSION = 2
_FEATURES = ("fvvgraph.features", 2)
_MATCHES = ("fvvgraph.library-matches", 2)
#: What a match file holds besides the match columns: its meta and the pairs' summaries.
_MATCH_FIELDS = ("meta", "pair_a", "pair_count", "best_ij", "best_score", "best_mm")
#: The lock file every writer of a library folder holds (see the module docstring).
_LOCK = ".lock"


def _writer(folder: Path, what: str) -> Any:
    return exclusive_lock(folder / _LOCK, holder=f"another process {what} this library")


def _pivot_meta(window: int) -> list[Any]:
    """How the stored pivot radii were defined: frames between pivots, the window, the
    distance (between window means, see :mod:`~.bounds`)."""
    return [PIVOT, int(window), "window means"]


def _meta(kind: tuple[str, int], **fields: Any) -> np.ndarray:
    return np.array(json.dumps({"format": kind[0], "version": kind[1], **fields}))


def _check_meta(path: Path, data: dict[str, np.ndarray], kind: tuple[str, int]) -> dict[str, Any]:
    if "meta" not in data:
        raise input_error(path, "missing; not written by fvvgraph", field="'meta'")
    meta = json.loads(str(data["meta"]))
    if meta.get("format") != kind[0] or meta.get("version") != kind[1]:
        raise FormatVersionError(
            f"{path}: 'format'/'version': expected '{kind[0]}' version {kind[1]}, got "
            f"{meta.get('format')!r} version {meta.get('version')!r}")
    return dict(meta)


class MatchLibrary:
    """A library folder (see the module docstring); open with :meth:`create` or :meth:`open`."""

    def __init__(self, folder: Path, document: dict[str, Any]) -> None:
        self.folder = folder
        self._doc = document
        self.preset = get_preset(str(document["parameters"]["preset"]))
        # The stored takes and features as read back from disk, kept for the next add: an
        # on-set session adds take after take, and reading the whole library each time cost
        # more than scoring the new take (see benchmarks/bench_engine.py).
        self._stored: tuple[list[Clip], list[FrameFeatures]] = ([], [])

    @classmethod
    def create(cls, folder: str | os.PathLike[str], preset: str | Preset = "default", *,
               threshold: str | float, window: int | None = None) -> MatchLibrary:
        """A new, empty library (refused if ``folder`` already holds one)."""
        root = Path(folder)
        with _writer(root, "creating"):
            return cls._create(root, preset, threshold, window)

    @classmethod
    def open_or_create(cls, folder: str | os.PathLike[str], preset: str | Preset = "default",
                       *, threshold: str | float, window: int | None = None) -> MatchLibrary:
        """The library in ``folder``, created with these parameters if there is none yet.

        Decided under the folder's lock, so two processes starting a library at once share one.
        The parameters are not checked against an existing library's: compare
        :attr:`threshold` and :attr:`window` where that matters.
        """
        root = Path(folder)
        with _writer(root, "creating"):
            if (root / "library.json").exists():
                return cls.open(root)
            return cls._create(root, preset, threshold, window)

    @classmethod
    def _create(cls, root: Path, preset: str | Preset, threshold: str | float,
                window: int | None) -> MatchLibrary:
        if (root / "library.json").exists():
            raise input_error(root / "library.json", "a library exists here already")
        p = get_preset(preset)
        if p.name not in ("paper", "default") or get_preset(p.name) != p:
            raise InputError(f"library: preset must be a built-in one by name, got {p.name!r}")
        thr = Threshold.parse(threshold)
        if thr.kind == "quantile":
            raise InputError(
                f"library: threshold {thr.spec!r} is a quantile; an on-set library needs an "
                "absolute one ('1.2' metres or '45mm' per joint), since a quantile over all "
                "pairs changes with every take")
        t = p.window if window is None else window
        if isinstance(t, bool) or int(t) != t or t < 0:
            raise InputError(f"window: expected an integer >= 0 (frames), got {window!r}")
        doc = {"format": LIBRARY_FORMAT, "version": LIBRARY_VERSION,
               "parameters": {"preset": p.name, "window": int(t), "threshold": thr.spec},
               "layout": None, "clips": []}
        write_json(root / "library.json", doc)
        return cls(root, doc)

    @classmethod
    def open(cls, folder: str | os.PathLike[str]) -> MatchLibrary:
        """An existing library; another format or version is refused naming the file."""
        root = Path(folder)
        return cls(root, cls._read_document(root))

    @staticmethod
    def _read_document(root: Path) -> dict[str, Any]:
        doc = read_json(root / "library.json")
        if isinstance(doc, dict) and doc.get("format") == LIBRARY_FORMAT \
                and doc.get("version") == 1:
            raise FormatVersionError(
                f"{root / 'library.json'}: 'version': this fvvgraph reads version "
                f"{LIBRARY_VERSION} of '{LIBRARY_FORMAT}', got 1 (made before match scores were "
                f"the same on every machine): detect its takes into a new library")
        check_format(doc, root / "library.json", "library", (LIBRARY_VERSION,))
        params = doc.get("parameters")
        if not isinstance(params, dict) or not {"preset", "window", "threshold"} <= set(params):
            raise input_error(root / "library.json", "expected preset, window and threshold",
                              field="parameters")
        if not isinstance(doc.get("clips"), list):
            raise input_error(root / "library.json", "expected a list", field="clips")
        return dict(doc)

    @property
    def names(self) -> list[str]:
        return [c["name"] for c in self._doc["clips"]]

    @property
    def frames(self) -> list[int]:
        """Frames of each stored take."""
        return [int(c["frames"]) for c in self._doc["clips"]]

    def clip_paths(self) -> list[Path]:
        """The stored takes' clip files."""
        return [self.folder / c["clip"] for c in self._doc["clips"]]

    def match_files(self) -> list[Path]:
        """The stored takes' match files (``matches/NNNN.npz``, written once by the add that
        stored the take): together the columns of :meth:`matchset`, which a ``matches.json``
        of version 2 names instead of holding them (see :mod:`fvvgraph.io.matchfile`)."""
        return [self.folder / c["matches"] for c in self._doc["clips"]]

    @property
    def window(self) -> int:
        return int(self._doc["parameters"]["window"])

    @property
    def threshold(self) -> Threshold:
        return Threshold.parse(self._doc["parameters"]["threshold"])

    def clips(self) -> list[Clip]:
        """Every stored take, in the order added."""
        return [load_clip(self.folder / c["clip"]) for c in self._doc["clips"]]

    def features(self) -> list[FrameFeatures]:
        """Every stored take's features (read back, not recomputed)."""
        return [self._load_features(c) for c in self._doc["clips"]]

    def _load_features(self, entry: dict[str, Any]) -> FrameFeatures:
        path = self.folder / entry["features"]
        data = load_npz(path, mmap=True)
        meta = _check_meta(path, data, _FEATURES)
        features = FrameFeatures(data["coords"], data["valid"], meta["alignment"],
                                 tuple(meta["joints"]))
        # The engine's pivot radii for the library's window, if stored with the pivots'
        # spacing and kind (an optional field: computed again for takes stored without it,
        # or with pivots of another kind).
        if "pivot_radii" in data and meta.get("pivot") == _pivot_meta(self.window):
            pivot_features(features, self.window, data["pivot_radii"])
        return features

    def _read_stored(self) -> tuple[list[Clip], list[FrameFeatures]]:
        """The stored takes and features, reading from disk only those not held yet."""
        clips, feats = self._stored
        rest = self._doc["clips"][len(clips):]
        # Mapped, not read: the engine touches a stored take's features where its tiles need
        # them, and its positions only for checks.
        clips = clips + [load_clip(self.folder / c["clip"], mmap=True) for c in rest]
        feats = feats + [self._load_features(c) for c in rest]
        self._stored = (clips, feats)
        return list(clips), list(feats)

    def add(self, new: Clip | Sequence[Clip], *, workers: int = 2, kernel: str = "auto",
            progress: Callable[[int], None] | None = None) -> MatchSet:
        """Add takes: compare each with every stored take and itself; returns the new pairs.

        A take whose joint layout differs from the library's, or whose name is taken, is
        refused before anything is computed or written.
        """
        takes = [new] if isinstance(new, Clip) else list(new)
        if not takes:
            raise InputError("library add: no clips given")
        with _writer(self.folder, "adding takes to"):
            self._refresh()
            return self._add(takes, workers=workers, kernel=kernel, progress=progress)

    def _refresh(self) -> None:
        """Read ``library.json`` again (under the lock): another process may have added takes
        since this one read it. Adds only append, so the takes held stay a prefix."""
        doc = self._read_document(self.folder)
        keys = ("preset", "window", "threshold")
        if any(doc["parameters"][k] != self._doc["parameters"][k] for k in keys) or \
                [c["name"] for c in doc["clips"][:len(self._doc["clips"])]] != self.names:
            raise InputError(
                f"{self.folder / 'library.json'}: changed under this session (parameters or "
                f"stored takes differ from those read before); open the library again")
        self._doc = doc

    def _add(self, takes: list[Clip], *, workers: int, kernel: str,
             progress: Callable[[int], None] | None) -> MatchSet:
        layout = self._doc["layout"]
        names = set(self.names)
        for c in takes:
            if not isinstance(c, Clip):
                raise InputError(f"library add: expected Clip, got {type(c).__name__}")
            if layout is not None and list(c.layout.joints) != layout["joints"]:
                raise InputError(
                    f"clip '{c.name}': layout '{c.layout.name}' ({c.n_joints} joints) differs "
                    f"from the library's '{layout['name']}' ({len(layout['joints'])} joints)")
            layout = layout or {"name": c.layout.name, "joints": list(c.layout.joints)}
            if c.name in names:
                raise InputError(f"library add: clip name '{c.name}' is already in the library")
            names.add(c.name)
        old = len(self._doc["clips"])
        stored_clips, stored_feats = self._read_stored()
        clips = stored_clips + takes
        feats = stored_feats + [frame_features(c, self.preset.alignment) for c in takes]
        pairs = [(a, b) for b in range(old, len(clips)) for a in range(b + 1)]
        pairs.sort()
        result = run_engine(clips, self.preset, window=self.window, threshold=self.threshold,
                            progress=progress, workers=workers, kernel=kernel, features=feats,
                            pairs=pairs)
        doc = json.loads(json.dumps(self._doc))
        doc["layout"] = layout
        for k, (clip, feat) in enumerate(zip(takes, feats[old:], strict=True), start=old):
            stem = f"{k:04d}"
            entry: dict[str, Any] = {"name": clip.name, "frames": clip.n_frames,
                                     "fps": clip.fps,
                                     "layout": clip.layout.name, "labels": list(clip.labels),
                                     "source": clip.source or None, "take": clip.take,
                                     "take_start": clip.take_start,
                                     "clip": f"clips/{stem}.npz",
                                     "features": f"features/{stem}.npz",
                                     "matches": f"matches/{stem}.npz"}
            # Uncompressed: on set a take is written once and every stored take read back
            # when the library is opened; zlib took 10% of a library build.
            save_clip(clip, self.folder / entry["clip"], compress=False)
            save_npz(self.folder / entry["features"], {
                "meta": _meta(_FEATURES, alignment=feat.alignment, joints=list(feat.joints),
                              pivot=_pivot_meta(self.window)),
                "coords": feat.coords, "valid": feat.valid,
                "pivot_radii": pivot_features(feat, self.window).radii}, compress=False)
            self._save_matches(self.folder / entry["matches"], result.matchset, k)
            doc["clips"].append(entry)
        doc["parameters"]["metres"] = result.matchset.parameters["threshold"]["metres"]
        write_json(self.folder / "library.json", doc)
        self._doc = doc
        # What load_clip will read back (it names a clip without a source by its file), so a
        # later add need not read these takes again.
        kept = [c.with_(source=c.source or str(self.folder / e["clip"]))
                for c, e in zip(takes, doc["clips"][old:], strict=True)]
        self._stored = (stored_clips + kept, stored_feats + feats[old:])
        return result.matchset

    @staticmethod
    def _save_matches(path: Path, ms: MatchSet, b: int) -> None:
        sel = ms.matches["b"] == b
        pairs = [p for p in ms.pairs if p.b == b]
        best = [p.best for p in pairs]
        save_npz(path, {
            "meta": _meta(_MATCHES, parameters=dict(ms.parameters)),
            **{name: ms.matches[name][sel] for name in MATCH_COLUMNS},
            "pair_a": np.array([p.a for p in pairs], np.int64),
            "pair_count": np.array([p.count for p in pairs], np.int64),
            "best_ij": np.array([(-1, -1) if x is None else (x.i, x.j) for x in best],
                                np.int64).reshape(-1, 2),
            "best_score": np.array([np.nan if x is None else x.score for x in best]),
            "best_mm": np.array([np.nan if x is None else x.score_per_joint_mm for x in best]),
        }, compress=False)

    def matchset(self) -> MatchSet:
        """All match points of the library, as :func:`find_match_points` would give them."""
        return self.matchset_and_files()[0]

    def matchset_and_files(self) -> tuple[MatchSet, list[ColumnFile]]:
        """:meth:`matchset`, and the match files it was read from as a ``matches.json`` of
        version 2 names them (each file read once: :func:`~fvvgraph.io.matchfile.write_matches`
        takes these without reading the files again)."""
        joints = len(self._doc["layout"]["joints"]) if self._doc["layout"] else 0
        infos = tuple(MatchedClip(c["name"], int(c["frames"]), float(c["fps"]), joints, c["layout"],
                               tuple(c["labels"]), c["source"], c["take"], int(c["take_start"]))
                      for c in self._doc["clips"])
        pairs: list[PairSummary] = []
        columns: dict[str, list[np.ndarray]] = {name: [] for name in MATCH_COLUMNS}
        parameters: dict[str, Any] = {}
        files: list[ColumnFile] = []
        for b, entry in enumerate(self._doc["clips"]):
            path = self.folder / entry["matches"]
            data, file = read_column_file(path, also=_MATCH_FIELDS)
            parameters = _check_meta(path, data, _MATCHES)["parameters"]
            for k, a in enumerate(data["pair_a"].tolist()):
                i, j = data["best_ij"][k].tolist()
                best = None if i < 0 else BestMatch(i, j, float(data["best_score"][k]),
                                                    float(data["best_mm"][k]))
                pairs.append(PairSummary(a, b, int(data["pair_count"][k]), best))
            for name in MATCH_COLUMNS:
                columns[name].append(data[name])
            files.append(file)
        cols = {name: np.concatenate(v) if v else np.empty(0) for name, v in columns.items()}
        order = np.lexsort((cols["j"], cols["i"], cols["b"], cols["a"])) if cols["a"].size \
            else np.empty(0, np.int64)
        pairs.sort(key=lambda p: (p.a, p.b))
        return MatchSet(infos, parameters, tuple(pairs),
                        {name: v[order] for name, v in cols.items()}), files
