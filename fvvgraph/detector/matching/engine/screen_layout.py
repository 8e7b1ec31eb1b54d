"""What the single-precision screen's kernels and their callers agree on (fvvgraph/_c/constants.h
holds the same values for the C kernels; a test keeps them equal)."""

from __future__ import annotations

__all__ = ["PRUNED", "SCREEN_CHUNK"]

#: The screened score given to cells the lower bound ruled out (finite: they stay candidates;
#: a power of two, so that float32 and float64 compare it equal).
PRUNED = 2.0**127
#: Columns scored together where only some cells of a row are needed (two AVX2 float32 lanes).
SCREEN_CHUNK = 16
