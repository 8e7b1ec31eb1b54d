"""The length unit of a motion capture file: given, stated by the file, or picked by size.

A BVH file does not say its unit; a TRC file states one in its header. Readers convert to
metres once, with the unit :func:`choose_units` decides:

* a unit of :data:`~fvvgraph.conventions.LENGTH_UNITS` given by the caller is used as given;
* ``'auto'`` takes the unit the file states, if it states one;
* otherwise ``'auto'`` measures the performer's standing height in file units
  (:func:`standing_height`) and takes the one unit that makes it a human height
  (:data:`~fvvgraph.conventions.HUMAN_HEIGHT_M`, 1.2 to 2.2 m). No two units are closer than a
  factor 2.2 (``cmu`` to ``inch``) and the range spans less than that, so at most one fits.
  When none fits the file is refused, with the height each unit would give.

The decision is logged in one line (logger ``fvvgraph.io.units``, INFO; the command line shows
it) and kept with the clip (:attr:`~fvvgraph.clip.Clip.file_units`, ``units_note``), so that a
command re-reading the file later reads it in the same unit.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass

import numpy as np

from fvvgraph.conventions import HUMAN_HEIGHT_M, LENGTH_UNITS, UNITS_CHOICES
from fvvgraph.errors import input_error

__all__ = ["UnitChoice", "check_units", "choose_units", "standing_height"]

log = logging.getLogger(__name__)

#: Over frames, the percentile of the skeleton's extent taken as its standing height: high, so
#: a take of crouches or falls still shows the performer's height, below the top, so a few bad
#: frames (a joint flung away) do not.
_STANDING_PERCENTILE = 90.0
#: Frames :func:`standing_height` looks at, at most (spread evenly over the take).
_SAMPLED_FRAMES = 1024


@dataclass(frozen=True)
class UnitChoice:
    """A file's length unit and why it was taken.

    Parameters
    ----------
    unit : str
        A key of :data:`~fvvgraph.conventions.LENGTH_UNITS`.
    note : str
        One line saying how the unit was decided (given, stated by the file, or the height it
        gives the performer).
    """

    unit: str
    note: str

    @property
    def metres_per_unit(self) -> float:
        """Metres per file unit."""
        return LENGTH_UNITS[self.unit]


def check_units(units: str, source: str | os.PathLike[str] | None = None) -> str:
    """``units`` if it is one of :data:`~fvvgraph.conventions.UNITS_CHOICES`, else the
    :class:`~fvvgraph.errors.InputError` listing them."""
    if not isinstance(units, str) or units not in UNITS_CHOICES:
        raise input_error(source, f"expected one of {list(UNITS_CHOICES)}, got {units!r}",
                          field="'units'")
    return units


def standing_height(positions: np.ndarray) -> float:
    """The performer's standing height in the positions' own unit.

    Parameters
    ----------
    positions : (F, J, 3) float, file units
        Every joint (End Sites too: the head's is the top of the head); NaN where missing.

    Returns
    -------
    float
        Over frames (at most 1024, spread evenly over the take), the 90th percentile of the
        largest side of the bounding box of the frame's joints (standing, that side runs from
        the feet to the head, whichever axis is up); NaN when no frame has two joints.
    """
    pos = np.asarray(positions, dtype=np.float64)
    # every k-th frame, at most _SAMPLED_FRAMES of them: a percentile over a take does not
    # need each of its frames, and a long take is read faster
    pos = pos[:: -(-pos.shape[0] // _SAMPLED_FRAMES) or 1]
    finite = np.asarray(np.isfinite(pos).all(axis=2))
    if finite.all():
        high, low = pos.max(axis=1), pos.min(axis=1)
    else:
        usable = finite.sum(axis=1) >= 2
        if not usable.any():
            return float("nan")
        pos, finite = pos[usable], finite[usable]
        high = np.where(finite[..., None], pos, -np.inf).max(axis=1)
        low = np.where(finite[..., None], pos, np.inf).min(axis=1)
    return float(np.percentile((high - low).max(axis=1), _STANDING_PERCENTILE))


def _heights(height: float) -> str:
    return ", ".join(f"{unit} {height * mpu:.3g} m" for unit, mpu in LENGTH_UNITS.items())


def _human(height_m: float) -> bool:
    return bool(HUMAN_HEIGHT_M[0] <= height_m <= HUMAN_HEIGHT_M[1])


def choose_units(
    source: str | os.PathLike[str],
    units: str,
    positions: np.ndarray,
    *,
    rest_pose: np.ndarray | None = None,
    stated: str | None = None,
) -> UnitChoice:
    """Decide a file's length unit (see the module docstring) and log the decision.

    Parameters
    ----------
    source : path-like
        The file, for the message.
    units : {'auto', 'm', 'cm', 'mm', 'inch', 'ft', 'cmu'}
        What the caller asked for.
    positions : (F, J, 3) float, file units
        The clip's joints, for :func:`standing_height`.
    rest_pose : (J, 3) float, file units, optional
        The skeleton's rest pose (a BVH hierarchy's offsets), the second witness when the
        frames give no human height (a take spent lying or crawling).
    stated : str, optional
        The unit the file states (a TRC header's ``Units``), a key of ``LENGTH_UNITS``.

    Raises
    ------
    InputError
        ``units`` is not one of the choices, or ``'auto'`` finds no unit that makes the
        performer 1.2 to 2.2 m tall (the message gives the height each unit would give).
    """
    check_units(units, source)
    lo, hi = HUMAN_HEIGHT_M
    if units != "auto":
        note = f"given as {units}"
        if stated is not None and stated != units:
            note += f" (the file states {stated})"
            log.warning("%s: units %s as asked, though the file states %s", source, units,
                        stated)
        log.debug("%s: units %s", source, note)
        return UnitChoice(units, note)
    height = standing_height(positions)
    if stated is not None:
        metres = height * LENGTH_UNITS[stated]
        note = f"stated by the file ({stated}; standing height {metres:.2f} m)"
        if np.isfinite(height) and not _human(metres):
            log.warning("%s: the file states units %s, which make the performer %.3g m tall "
                        "(not %g to %g m); read as stated (give units to override: %s)",
                        source, stated, metres, lo, hi, _heights(height))
        log.info("%s: units %s", source, note)
        return UnitChoice(stated, note)
    witnesses = [("standing frames", height)]
    if rest_pose is not None:
        witnesses.append(("rest pose", standing_height(np.asarray(rest_pose)[None])))
    for what, h in witnesses:
        fits = [u for u, mpu in LENGTH_UNITS.items() if np.isfinite(h) and _human(h * mpu)]
        if fits:
            unit = min(fits, key=lambda u: abs(np.log(h * LENGTH_UNITS[u] / np.sqrt(lo * hi))))
            note = (f"auto: standing height {h:.4g} file units ({what}) is "
                    f"{h * LENGTH_UNITS[unit]:.2f} m in {unit}, the only unit of "
                    f"{', '.join(LENGTH_UNITS)} giving {lo:g} to {hi:g} m")
            log.info("%s: units %s", source, note)
            return UnitChoice(unit, note)
    said = "; ".join(f"{what} {h:.4g} file units: {_heights(h)}" if np.isfinite(h)
                     else f"{what}: no two joints" for what, h in witnesses)
    raise input_error(source, f"no unit makes the performer {lo:g} to {hi:g} m tall ({said}); "
                      f"give the file's unit (--units, one of {', '.join(LENGTH_UNITS)})",
                      field="units")
