"""``python -m fvvgraph.cli.fit_error_model``: fit the studio's 2D error model on a real capture.

A maintainer's tool, not a ``fvvgraph`` command: it remakes the model shipped as
``fvvgraph/studio/error_model/bundled.json`` (:mod:`fvvgraph.studio.error_model`) from the Pose2Sim
balancing trial's OpenPose keypoints, or from another capture folder::

    python -m fvvgraph.cli.fit_error_model [CAPTURE] [--out PATH]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from fvvgraph.studio.error_model import (
    BUNDLED_ERROR_MODEL,
    fit_capture_error_model,
    write_error_model,
)

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("capture", nargs="?", type=Path, default=None,
                        help="capture folder (default: the Pose2Sim balancing trial)")
    parser.add_argument("--layout", default="BODY_25B")
    parser.add_argument("--out", type=Path, default=BUNDLED_ERROR_MODEL)
    args = parser.parse_args(argv)
    path = args.capture
    if path is None:
        from fvvgraph.samples import pose2sim_demo

        path = pose2sim_demo()
    model = fit_capture_error_model(path, layout=args.layout)
    print(write_error_model(model, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
