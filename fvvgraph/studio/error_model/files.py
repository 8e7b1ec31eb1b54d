"""The error model's file (format ``fvvgraph.error_model`` v1, versioned JSON with the model's
provenance) and the model bundled with fvvgraph, fitted on the Pose2Sim balancing trial.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

from fvvgraph._io import read_json, write_json
from fvvgraph.errors import InputError
from fvvgraph.studio.error_model.geometry import VIEWS
from fvvgraph.studio.error_model.model import ERROR_MODEL_FORMAT, ERROR_MODEL_VERSION, ErrorModel

__all__ = [
    "BUNDLED_ERROR_MODEL", "bundled_error_model", "read_error_model", "write_error_model",
]


#: The model fitted on the Pose2Sim balancing trial's shipped OpenPose JSON.
BUNDLED_ERROR_MODEL = Path(__file__).with_name("bundled.json")


def write_error_model(model: ErrorModel, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` as versioned JSON (atomically)."""
    return write_json(path, model.to_dict())


def read_error_model(path: str | os.PathLike[str]) -> ErrorModel:
    """Read a model written by :func:`write_error_model` (raises naming the file and field)."""
    doc = read_json(path)
    where = str(path)
    if not isinstance(doc, dict) or doc.get("format") != ERROR_MODEL_FORMAT:
        raise InputError(f"{where}: 'format' must be {ERROR_MODEL_FORMAT!r}")
    if doc.get("version") != ERROR_MODEL_VERSION:
        raise InputError(f"{where}: 'version' must be {ERROR_MODEL_VERSION}, "
                         f"got {doc.get('version')!r}")
    try:
        tables = {key: {j: {v: (float(xy[0]), float(xy[1])) for v, xy in d.items()}
                        for j, d in doc[key].items()} for key in ("bias", "spread")}
        for key, table in tables.items():
            for j, d in table.items():
                if set(d) != set(VIEWS):
                    raise InputError(f"{where}: '{key}.{j}' must have the views {list(VIEWS)}")
        swap = {v: float(doc["swap_rate"][v]) for v in VIEWS}
        rhos = {k: float(doc[k]) for k in ("rho_bone", "rho_time", "rho_camera")}
        # optional: without per-pair rates every pair takes its view's rate, and without a
        # persistence frames are drawn independently
        swap_pairs = {str(p): {v: float(d[v]) for v in VIEWS}
                      for p, d in doc.get("swap_pairs", {}).items()}
        persistence = doc.get("swap_persistence")
        persistence = None if persistence is None else float(persistence)
        if persistence is not None and not 0.0 <= persistence <= 1.0:
            raise InputError(f"{where}: 'swap_persistence' must be in [0, 1], got {persistence}")
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise InputError(f"{where}: malformed error model ({exc!r})") from None
    return ErrorModel(bias=tables["bias"], spread=tables["spread"], swap_rate=swap,
                      provenance=dict(doc.get("provenance", {})), swap_pairs=swap_pairs,
                      swap_persistence=persistence, **rhos)


@functools.cache
def bundled_error_model() -> ErrorModel:
    """The model fitted on the Pose2Sim balancing trial (shipped with fvvgraph; read once a
    process, as every simulated clip and seed draws from it)."""
    return read_error_model(BUNDLED_ERROR_MODEL)
