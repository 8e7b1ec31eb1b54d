"""Named parameter sets of the detector: the paper's, and the project's default.

A :class:`Preset` holds every parameter from 2D keypoints to match points, so a ``matches.json``
records exactly how it was made. ``paper`` reproduces MacQuarrie & Steed (CVMP 2020): confidence
cutoff 0.5, least-squares ray triangulation, yaw-only Kabsch with centroid translation, summed
joint distances, temporal window t = 2, and match points = cells below a threshold.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from fvvgraph.errors import InputError

__all__ = [
    "MISSING_JOINTS", "PRESETS", "TRANSLATIONS", "Preset", "check_translation", "get_preset",
    "resolve_window",
]

#: Valid values of :attr:`Preset.missing_joints`.
MISSING_JOINTS = ("rescale", "sum")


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
    window : int, frames
        Temporal filter half-width t: ``S_w(i, j)`` averages ``S_s(i-t, j-t) … S_s(i+t, j+t)``.
    threshold : str
        Threshold spec (:class:`fvvgraph.detector.matching.matchpoints.Threshold`): ``"1.2"`` metres
        summed over joints, ``"45mm"`` mean millimetres per joint, ``"q0.05"`` / ``"5%"`` a
        quantile.
    local_minima : bool
        Keep only cells that are minima of their 8-neighbourhood (ties kept).
    self_exclusion : int, frames
        For a clip against itself, cells with ``|i - j| <= self_exclusion`` are trivial matches.
    missing_joints : {'rescale', 'sum'}
        Joints missing in either frame are left out of the sum; ``"rescale"`` multiplies the sum
        by ``J / J_valid`` so scores stay comparable, ``"sum"`` does not.
    thinning : int, frames
        Minimum spacing of the match points kept per clip pair, so one dip gives one transition
        (:mod:`fvvgraph.detector.matching.thinning`); 0 keeps every match point.
    """

    name: str
    description: str
    confidence_cutoff: float = 0.5
    triangulation: str = "paper"
    alignment: str = "centroid"
    window: int = 2
    threshold: str = "q0.05"
    local_minima: bool = True
    self_exclusion: int = 10
    missing_joints: str = "rescale"
    thinning: int = 0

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
        if int(self.window) != self.window or self.window < 0:
            raise InputError(f"{where}: 'window' must be an integer >= 0, got {self.window!r}")
        if int(self.self_exclusion) != self.self_exclusion or self.self_exclusion < 0:
            raise InputError(
                f"{where}: 'self_exclusion' must be an integer >= 0, got {self.self_exclusion!r}"
            )
        if self.missing_joints not in MISSING_JOINTS:
            raise InputError(
                f"{where}: 'missing_joints' must be one of {list(MISSING_JOINTS)}, "
                f"got {self.missing_joints!r}"
            )
        if int(self.thinning) != self.thinning or self.thinning < 0:
            raise InputError(
                f"{where}: 'thinning' must be an integer >= 0 (frames), got {self.thinning!r}"
            )
        object.__setattr__(self, "thinning", int(self.thinning))
        object.__setattr__(self, "window", int(self.window))
        object.__setattr__(self, "self_exclusion", int(self.self_exclusion))

    def to_dict(self) -> dict[str, Any]:
        """Every parameter as JSON-ready values (the description left out)."""
        out = asdict(self)
        out.pop("description")
        return {"preset": out.pop("name"), **out}


#: The built-in presets.
PRESETS: dict[str, Preset] = {
    "paper": Preset(
        name="paper",
        description=(
            "MacQuarrie & Steed (CVMP 2020) exactly: 2D joints with confidence < 0.5 ignored, "
            "least-squares ray triangulation, yaw-only Kabsch with centroid translation, summed "
            "Euclidean joint distance, temporal window 2; every cell below the threshold "
            "(default the 5% quantile) is a match point."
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
            "their 8-neighbourhood, thinned to one per dip (9 frames apart per clip pair, "
            "about a blend)."
        ),
        confidence_cutoff=0.2,
        triangulation="robust",
        # Measured on the two real takes (jump at the cut, mm per joint, against the score):
        # scores <= 25 mm jump median 22 / p95 30; <= 40 mm: median 36 / p95 57. The graph's cut
        # check keeps jumps <= 30 mm, and no match point scoring above 40 mm passes it, so 40 mm
        # loses nothing a designer would ship while keeping detection small.
        threshold="40mm",
        local_minima=True,
        thinning=9,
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
