"""Named parameter sets of the detector: the paper's, and the project's default.

A :class:`Preset` holds every parameter from 2D keypoints to match points, so a ``matches.json``
records exactly how it was made. ``paper`` reproduces MacQuarrie & Steed (CVMP 2020): confidence
cutoff 0.5, least-squares ray triangulation, yaw-only Kabsch with centroid translation, summed
joint distances, temporal window t = 2 frames at the paper's 30 fps, and match points = cells
below a threshold.

Durations are given in seconds and converted to frames at the clips' frame rate
(:meth:`Preset.at_fps`, rounded to the nearest frame): a preset's ``window``, ``self_exclusion``
and ``thinning`` are frame counts *at its* ``fps``. The built-in presets are given at 30 fps; the
paper's window of 2 frames at 30 fps is 1/15 s, which reads as 4 frames at 60 fps, 8 at 120 fps
and 2 (1.6 rounded) at 24 fps (``docs/time_and_joints.md``).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, replace
from typing import Any

from fvvgraph.errors import InputError

__all__ = ["JOINT_SETS", "MISSING_JOINTS", "PAPER_FPS", "PRESETS", "TRANSLATIONS", "Duration",
           "Preset", "check_translation", "frames_at", "get_preset", "resolve_window"]

#: Valid values of :attr:`Preset.missing_joints`.
MISSING_JOINTS = ("rescale", "sum")

#: Valid values of :attr:`Preset.joints`: the joints scores are taken on.
JOINT_SETS = ("layout", "body")

#: The paper's capture rate, frames per second: its frame counts are counted at this rate, and
#: a preset not yet converted for a clip's rate (:meth:`Preset.at_fps`) is at this rate.
PAPER_FPS = 30.0


def frames_at(seconds: float, fps: float) -> int:
    """``seconds`` as a whole number of frames at ``fps``, rounded to the nearest (halves up).

    The product is rounded to 1e-9 first so that a duration given as ``k / fps`` (the paper's
    ``2 / 30`` s) is exactly ``k`` frames whatever the last bit of the division.
    """
    return math.floor(round(float(seconds) * float(fps), 9) + 0.5)


#: Valid values of a preset's ``alignment``: the translation model of the yaw alignment
#: (:mod:`fvvgraph.detector.matching.align`).
TRANSLATIONS = ("centroid", "floor")


def check_translation(translation: str) -> str:
    """Return ``translation`` if it is one of :data:`TRANSLATIONS`, else raise listing them."""
    if translation not in TRANSLATIONS:
        raise InputError(
            f"alignment: expected one of {list(TRANSLATIONS)}, got {translation!r}"
        )
    return translation


_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(s|f|frames?)?\s*$")


@dataclass(frozen=True)
class Duration:
    """A duration as a user writes it: ``"0.3s"`` (seconds) or ``"9"`` / ``"9f"`` (frames).

    Attributes
    ----------
    value : float
        Seconds, or a whole number of frames.
    unit : {'s', 'frames'}
    """

    value: float
    unit: str

    @classmethod
    def parse(cls, text: str | float, what: str = "duration") -> Duration:
        """Parse ``text``; a malformed one raises :class:`InputError` naming ``what``."""
        m = _DURATION.match(str(text))
        if m is None:
            raise InputError(f"{what}: expected seconds ('0.3s') or frames ('9', '9f'), "
                             f"got {text!r}")
        value, unit = float(m.group(1)), "s" if m.group(2) == "s" else "frames"
        if unit == "frames" and value != int(value):
            raise InputError(f"{what}: a number of frames must be whole, got {text!r} (write "
                             "seconds as '0.3s')")
        return cls(value, unit)

    def frames(self, fps: float) -> int:
        """Whole frames at ``fps`` (seconds rounded as :func:`frames_at`)."""
        return int(self.value) if self.unit == "frames" else frames_at(self.value, fps)

    def __str__(self) -> str:
        return f"{self.value:g}s" if self.unit == "s" else f"{int(self.value)} frames"


@dataclass(frozen=True)
class Preset:
    """Every parameter of the detector.

    Parameters
    ----------
    name : str
    description : str
        One paragraph, shown by ``fvvgraph detect --help``.
    confidence_cutoff : float
        2D joints with a lower confidence are ignored by triangulation.
    triangulation : {'paper', 'robust'}
        Method of :func:`fvvgraph.detector.triangulation.triangulate.triangulate_keypoints`.
    alignment : {'centroid', 'floor'}
        Translation model of the yaw-only Kabsch
        (:func:`fvvgraph.detector.matching.align.yaw_align`).
    window_seconds : float, seconds
        Temporal filter half-width t: ``S_w(i, j)`` averages ``S_s(i-t, j-t) … S_s(i+t, j+t)``
        (``window``: t in frames at ``fps``).
    threshold : str
        Threshold spec (:class:`fvvgraph.detector.matching.matchpoints.Threshold`): ``"1.2"`` metres
        summed over joints, ``"45mm"`` mean millimetres per joint, ``"q0.05"`` / ``"5%"`` a
        quantile.
    local_minima : bool
        Keep only cells that are minima of their 8-neighbourhood (ties kept).
    self_exclusion_seconds : float, seconds
        For a clip against itself, cells with ``|i - j| <= self_exclusion`` (frames at ``fps``)
        are trivial matches.
    missing_joints : {'rescale', 'sum'}
        Joints missing in either frame are left out of the sum; ``"rescale"`` multiplies the sum
        by ``J / J_valid`` so scores stay comparable, ``"sum"`` does not.
    thinning_seconds : float, seconds
        Minimum spacing of the match points kept per clip pair, so one dip gives one transition
        (:mod:`fvvgraph.detector.matching.thinning`; ``thinning`` in frames at ``fps``); 0 keeps
        every match point.
    joints : {'layout', 'body'}
        The joints scores are summed over: every joint of the clips' layout (the paper), or the
        canonical body joints (:data:`fvvgraph.skeleton.BODY_JOINTS`, mapped from the layout by
        :func:`fvvgraph.detector.matching.prepare.detection_clips`), so that a threshold in mm
        per joint means the same on every skeleton.
    fps : float, frames per second
        The frame rate the frame counts (``window``, ``self_exclusion``, ``thinning``) are
        converted at; :meth:`at_fps` converts for another.
    """

    name: str
    description: str
    confidence_cutoff: float = 0.5
    triangulation: str = "paper"
    alignment: str = "centroid"
    window_seconds: float = 2 / PAPER_FPS
    threshold: str = "q0.05"
    local_minima: bool = True
    self_exclusion_seconds: float = 10 / PAPER_FPS
    missing_joints: str = "rescale"
    thinning_seconds: float = 0.0
    joints: str = "layout"
    fps: float = PAPER_FPS

    def __post_init__(self) -> None:
        where = f"preset '{self.name}'"
        if not (0.0 <= self.confidence_cutoff <= 1.0):
            raise InputError(
                f"{where}: 'confidence_cutoff' must be in [0, 1], got {self.confidence_cutoff!r}"
            )
        if self.triangulation not in ("paper", "robust"):
            raise InputError(
                f"{where}: 'triangulation' must be one of ['paper', 'robust'], "
                f"got {self.triangulation!r}"
            )
        check_translation(self.alignment)
        if not (isinstance(self.fps, int | float) and math.isfinite(self.fps) and self.fps > 0):
            raise InputError(f"{where}: 'fps' must be a positive number, got {self.fps!r}")
        for key in ("window_seconds", "self_exclusion_seconds", "thinning_seconds"):
            value = getattr(self, key)
            if (isinstance(value, bool) or not isinstance(value, int | float)
                    or not math.isfinite(value) or value < 0):
                raise InputError(f"{where}: '{key}' must be a number of seconds >= 0, "
                                 f"got {value!r}")
            object.__setattr__(self, key, float(value))
        object.__setattr__(self, "fps", float(self.fps))
        if self.joints not in JOINT_SETS:
            raise InputError(f"{where}: 'joints' must be one of {list(JOINT_SETS)}, "
                             f"got {self.joints!r}")
        if self.missing_joints not in MISSING_JOINTS:
            raise InputError(
                f"{where}: 'missing_joints' must be one of {list(MISSING_JOINTS)}, "
                f"got {self.missing_joints!r}"
            )

    @property
    def window(self) -> int:
        """Temporal window half-width t, frames at :attr:`fps`."""
        return frames_at(self.window_seconds, self.fps)

    @property
    def self_exclusion(self) -> int:
        """Trivial-match band of a clip against itself, frames at :attr:`fps`."""
        return frames_at(self.self_exclusion_seconds, self.fps)

    @property
    def thinning(self) -> int:
        """Minimum spacing of the match points kept per clip pair, frames at :attr:`fps`."""
        return frames_at(self.thinning_seconds, self.fps)

    def at_fps(self, fps: float) -> Preset:
        """This preset with its durations counted in frames at ``fps``."""
        return replace(self, fps=fps)

    def to_dict(self) -> dict[str, Any]:
        """Every parameter as JSON-ready values (the description left out), the durations in
        seconds and as the frames they are at :attr:`fps`."""
        out = asdict(self)
        out.pop("description")
        out.update(window=self.window, self_exclusion=self.self_exclusion,
                   thinning=self.thinning)
        return {"preset": out.pop("name"), **out}


#: The built-in presets.
PRESETS: dict[str, Preset] = {
    "paper": Preset(
        name="paper",
        description=(
            "MacQuarrie & Steed (CVMP 2020) exactly: 2D joints with confidence < 0.5 ignored, "
            "least-squares ray triangulation, yaw-only Kabsch with centroid translation, summed "
            "Euclidean joint distance over the layout's joints, temporal window 2 frames at "
            "30 fps (1/15 s); every cell below the threshold (default the 5% quantile) is a "
            "match point."
        ),
        local_minima=False,
    ),
    "default": Preset(
        name="default",
        description=(
            "The paper's metric on better skeletons and sharper match points: robust "
            "triangulation (undistorted rays, camera-pair consensus, left/right swap test, "
            "confidence- and distance-weighted reweighted least squares; 2D joints with "
            "confidence < 0.2 ignored); match points are cells scoring at most 40 mm per "
            "joint (an absolute limit, the same for every capture) that are local minima of "
            "their 8-neighbourhood, thinned to one per dip (0.3 s apart per clip pair, about "
            "a blend)."
        ),
        confidence_cutoff=0.2,
        triangulation="robust",
        # Measured on the two real takes (jump at the cut, mm per joint, against the score):
        # scores <= 25 mm jump median 22 / p95 30; <= 40 mm: median 36 / p95 57. The graph's cut
        # check keeps jumps <= 30 mm, and no match point scoring above 40 mm passes it, so 40 mm
        # loses nothing a designer would ship while keeping detection small.
        threshold="40mm",
        local_minima=True,
        thinning_seconds=9 / PAPER_FPS,
    ),
    "body": Preset(
        name="body",
        description=(
            "The default preset on the 12 canonical body joints (shoulders, elbows, wrists, "
            "hips, knees, ankles, mapped from any skeleton by name): scores, the threshold "
            "and the build's cut check mean the same on every skeleton, whatever joints a "
            "file adds (fingers, toes, spine). Match points score at most 45 mm per body "
            "joint."
        ),
        confidence_cutoff=0.2,
        triangulation="robust",
        # Measured on the two real takes, scores and jumps at the cut over the body joints:
        # the graph's cut check keeps jumps <= 30 mm, and no match point scoring above 45 mm
        # passes it (the highest passing scores 44.7 mm; at 40 mm one of 257 passing is lost).
        threshold="45mm",
        local_minima=True,
        thinning_seconds=9 / PAPER_FPS,
        joints="body",
    ),
}


def get_preset(preset: str | Preset) -> Preset:
    """A preset by name (or ``preset`` itself); an unknown name raises listing the valid ones."""
    if isinstance(preset, Preset):
        return preset
    try:
        return PRESETS[preset]
    except (KeyError, TypeError):
        raise InputError(
            f"preset: expected one of {sorted(PRESETS)}, got {preset!r}"
        ) from None


def resolve_window(preset: Preset, window: int | None) -> int:
    """The temporal window to filter with, frames: ``window`` if given, else the preset's.

    A ``window`` that is not an integer >= 0 (a bool included) raises naming the option.
    """
    t = preset.window if window is None else window
    if isinstance(t, bool) or int(t) != t or t < 0:
        raise InputError(f"window: expected an integer >= 0 (frames), got {window!r}")
    return int(t)
