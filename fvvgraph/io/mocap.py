"""Motion capture clip files: one entry point for ``.npz``, ``.bvh``, ``.trc`` and DeepMimic.

The readers live in :mod:`fvvgraph.io.bvh`, :mod:`fvvgraph.io.trc` and
:mod:`fvvgraph.io.deepmimic`; this module re-exports them and dispatches on the file suffix with
:func:`read_clip_file`.
"""

from __future__ import annotations

import os
from pathlib import Path

from fvvgraph.clip import Clip, load_clip
from fvvgraph.errors import input_error
from fvvgraph.io.bvh import BVH_UNITS, read_bvh, read_bvh_layout
from fvvgraph.io.deepmimic import read_deepmimic
from fvvgraph.io.trc import TRC_UNITS, conform_to_layout, read_trc, write_trc
from fvvgraph.io.units import check_units
from fvvgraph.skeleton import SkeletonLayout, get_layout

__all__ = [
    "BVH_UNITS",
    "CLIP_SUFFIXES",
    "TRC_UNITS",
    "read_bvh",
    "read_bvh_layout",
    "read_clip_file",
    "read_deepmimic",
    "read_trc",
    "write_trc",
]

#: Suffixes :func:`read_clip_file` reads.
CLIP_SUFFIXES = (".npz", ".bvh", ".trc", ".txt")


def read_clip_file(
    path: str | os.PathLike[str],
    *,
    name: str | None = None,
    layout: str | SkeletonLayout | None = None,
    units: str = "auto",
) -> Clip:
    """Read a clip from ``.npz`` (fvvgraph), ``.bvh``, ``.trc`` or ``.txt`` (a DeepMimic motion),
    by suffix (case-insensitive).

    Parameters
    ----------
    path : path
    name : str, optional
        Clip name (default: the file's own, i.e. the stem for BVH/TRC).
    layout : str or SkeletonLayout, optional
        Joints to keep, by name, in this layout's order (every layout joint must be in the
        file); for TRC also how markers become joints (see :func:`read_trc`).
    units : {'auto', 'm', 'cm', 'mm', 'inch', 'ft', 'cmu'}
        The length unit of a ``.bvh`` or ``.trc`` file (see :func:`read_bvh`, :func:`read_trc`);
        an ``.npz`` clip is metres and keeps the unit it records of its own source.

    Returns
    -------
    Clip
        Positions in metres. BVH and TRC clips have no labels (the caller applies a
        :class:`~fvvgraph.labels.LabelTable`); an ``.npz`` keeps the labels it was saved with.
    """
    check_units(units, path)
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in CLIP_SUFFIXES:
        raise input_error(
            p, f"unknown clip file type {p.suffix or '(none)'!r}; expected one of "
            f"{', '.join(CLIP_SUFFIXES)}"
        )
    if suffix == ".trc":
        clip = read_trc(p, layout=layout, units=units)
    else:
        # DeepMimic motion files are metres by their format: no unit to read or guess.
        clip = load_clip(p) if suffix == ".npz" else read_bvh(p, units=units) \
            if suffix == ".bvh" else read_deepmimic(p)
        if layout is not None:
            target = get_layout(layout) if isinstance(layout, str) else layout
            positions, confidence = conform_to_layout(
                clip.positions, clip.confidence, clip.layout.joints, target, str(p)
            )
            keep = [clip.layout.index(j) for j in target.joints]
            extras = {k: v[:, keep] if v.ndim >= 2 and v.shape[1] == clip.n_joints else v
                      for k, v in clip.extras.items()}
            clip = clip.with_(positions=positions, confidence=confidence, layout=target,
                              extras=extras)
    return clip.with_(name=name) if name is not None else clip
