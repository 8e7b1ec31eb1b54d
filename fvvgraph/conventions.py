"""The one glossary of fvvgraph's conventions: units, axes, time, rotations, file formats.

Everything in the package follows these; exporters state them in the files they write.

Space
    Metres, right-handed, **Y up**. A file's own length unit (:data:`LENGTH_UNITS`) is converted
    once, at the reader: given (``--units``), stated by the file (a TRC header), or picked so
    that the performer stands :data:`HUMAN_HEIGHT_M` tall (``'auto'``, see
    :mod:`fvvgraph.io.units`). The floor is the XZ plane (``y = 0`` for mocap once grounded).
    A *yaw* is a rotation about +Y by an angle in radians, counter-clockwise seen from above
    (it takes +X towards -Z). A *floor offset* is a translation ``(x, z)`` in the floor plane.

Time
    Frames at the clip's ``fps`` (a float: 30, 29.97, 60 …). Frame ranges are half-open
    ``[start, stop)``. Seconds appear only where stated (``seconds = frames / fps``).

Arrays
    ``positions`` are ``(F, J, 3) float64`` metres; missing joints are NaN with confidence 0.
    Multi-view arrays are cameras-first: 2D points ``(C, F, J, 2)`` pixels, confidences
    ``(C, F, J)``.
    Pixel coordinates follow OpenCV and OpenPose: x right, y down, ``(0, 0)`` the centre of the
    top-left pixel.

Rotations
    Quaternions inside the package are ``(x, y, z, w)`` (scipy's order); USD wants ``(w, x, y, z)``
    and the conversion happens at that boundary only.

Cameras
    OpenCV pinhole: intrinsics ``K`` (3x3), distortion ``(k1, k2, p1, p2[, k3])``, world→camera
    ``R`` (3x3) and ``t`` (3,) so that ``x_cam = R @ x_world + t``. Camera z looks forward, y down.
    Cameras are matched by name (see :func:`normalise_camera_name`), never by file order.

Files
    Every file fvvgraph writes carries ``"format": "fvvgraph.<kind>"`` and an integer ``"version"``,
    is written atomically (temporary file + rename), and is JSON or ``.npz`` — never pickle.
"""

from __future__ import annotations

import re

__all__ = [
    "DEFAULT_FPS",
    "FORMAT_PREFIX",
    "HUMAN_HEIGHT_M",
    "LENGTH_UNITS",
    "METRES_PER_UNIT",
    "QUATERNION_ORDER",
    "UNITS_CHOICES",
    "UP_AXIS",
    "UP_CHOICES",
    "UP_INDEX",
    "normalise_camera_name",
]

#: The up axis, as USD and glTF want it stated.
UP_AXIS = "Y"
#: How a capture may state its calibration world's up axis (``"auto"``: estimated from the
#: cameras); every reconstructed take is turned into fvvgraph's Y-up frame.
UP_CHOICES = ("auto", "x", "y", "z", "-x", "-y", "-z")
#: Index of the up axis in a position vector.
UP_INDEX = 1
#: Positions are metres.
METRES_PER_UNIT = 1.0
#: Metres per unit of each length unit a mocap file may be written in. ``cmu`` is the unit of
#: the CMU motion capture database's BVH conversions: 1/0.45 inch (about 0.0564 m).
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "ft": 0.3048,
                "cmu": 0.0254 / 0.45}
#: What a reader's ``units`` (and the ``--units`` option) accepts: a unit, or ``'auto'``.
UNITS_CHOICES = ("auto", *LENGTH_UNITS)
#: The standing heights (metres) ``units='auto'`` takes for a performer: the one unit of
#: :data:`LENGTH_UNITS` that puts the performer's height in this range is the file's.
HUMAN_HEIGHT_M = (1.2, 2.2)
#: Order of quaternion components inside the package.
QUATERNION_ORDER = "xyzw"
#: Frame rate assumed where a source does not state one (OpenPose JSON has none): the paper's.
DEFAULT_FPS = 30.0
#: Prefix of the ``format`` field of every file fvvgraph writes.
FORMAT_PREFIX = "fvvgraph."

_SUFFIXES = ("_json", "-json", ".json", "_keypoints", "_images", "_img", "_video", "_videos")


def normalise_camera_name(name: str) -> str:
    """The key under which a camera name is matched across calibration, keypoints and videos.

    Lower-cases, drops a trailing ``_json``-like suffix and every character that is not a letter or
    a digit, and strips leading zeros from each run of digits. So Pose2Sim's keypoint folder
    ``cam1_json``, its files ``cam01.0000.json`` and its calibration section ``cam_01`` all match::

        >>> normalise_camera_name("cam1_json"), normalise_camera_name("cam_01")
        ('cam1', 'cam1')
    """
    key = name.strip().lower()
    for suffix in _SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            key = key[: -len(suffix)]
    key = re.sub(r"[^0-9a-z]", "", key)
    return re.sub(r"\d+", lambda m: str(int(m.group(0))), key)
