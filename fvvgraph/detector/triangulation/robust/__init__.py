"""The robust triangulation: ray-pair consensus, left/right swap repair, reweighted refinement.

:mod:`~.solve` runs the method (:func:`triangulate_robust`); :mod:`~.blocks` its per-block steps;
:mod:`~.consensus` the pair proposals and swap detection; :mod:`~.gate` the noise estimate and
gate; :mod:`~.refine` the reweighted least squares and Levenberg–Marquardt; :mod:`~.rays` the
error measured along rays.
"""

from __future__ import annotations

from fvvgraph.detector.triangulation.robust.solve import (
    REASONS,
    RobustTriangulation,
    triangulate_robust,
)

__all__ = ["REASONS", "RobustSettings", "RobustTriangulation", "triangulate_robust"]
