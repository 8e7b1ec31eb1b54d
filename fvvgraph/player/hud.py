"""HUD text: a monospace glyph atlas rasterised once with Pillow, and the layout of text as quads.

The font is matplotlib's bundled DejaVu Sans Mono (matplotlib is a core dependency and brings
Pillow), so the HUD looks the same on every machine and needs no system fonts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fvvgraph.errors import InputError

__all__ = ["FIRST_CHAR", "GlyphAtlas", "glyph_atlas", "layout_text"]

#: Printable ASCII is what the atlas holds; other characters are drawn as '?'.
FIRST_CHAR, LAST_CHAR = 32, 126
_COLUMNS = 16


@dataclass(frozen=True, eq=False)
class GlyphAtlas:
    """A grid of equally sized glyph cells.

    Parameters
    ----------
    image : (H, W) uint8
        Coverage (0 transparent … 255 opaque), row 0 at the top.
    cell : (width, height) int, pixels
        Size of one glyph cell (the advance and the line height).
    columns : int
        Cells per atlas row; glyph ``k`` sits at column ``k % columns``, row ``k // columns``.
    """

    image: np.ndarray
    cell: tuple[int, int]
    columns: int

    def index(self, char: str) -> int:
        """Cell index of ``char`` ('?' for characters outside printable ASCII)."""
        code = ord(char)
        if not FIRST_CHAR <= code <= LAST_CHAR:
            code = ord("?")
        return code - FIRST_CHAR


@lru_cache(maxsize=8)
def glyph_atlas(pixel_size: int = 16) -> GlyphAtlas:
    """Rasterise printable ASCII in DejaVu Sans Mono at ``pixel_size`` px (cached per size)."""
    from matplotlib import font_manager
    from PIL import Image, ImageDraw, ImageFont

    if not 6 <= pixel_size <= 128:
        raise InputError(f"HUD font size must be 6..128 px, got {pixel_size}")
    path = font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans Mono"),
                                 fallback_to_default=True)
    font = ImageFont.truetype(path, pixel_size)
    ascent, descent = font.getmetrics()
    width = int(np.ceil(font.getlength("M")))
    height = ascent + descent
    n = LAST_CHAR - FIRST_CHAR + 1
    rows = -(-n // _COLUMNS)
    image = Image.new("L", (_COLUMNS * width, rows * height), 0)
    draw = ImageDraw.Draw(image)
    for k in range(n):
        x, y = (k % _COLUMNS) * width, (k // _COLUMNS) * height
        draw.text((x, y), chr(FIRST_CHAR + k), fill=255, font=font)
    pixels = np.asarray(image, dtype=np.uint8).copy()
    pixels.flags.writeable = False
    return GlyphAtlas(image=pixels, cell=(width, height), columns=_COLUMNS)


def layout_text(lines: Sequence[str], atlas: GlyphAtlas, origin: tuple[int, int] = (8, 6),
                ) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Place ``lines`` top-left as glyph cells.

    Returns
    -------
    glyphs : (N, 3) float32
        One row per visible character: pixel x and y of its cell's top-left corner (y down)
        and its atlas index. Spaces are left out.
    panel : (x, y, width, height) int, pixels
        A box around all the text, with a margin (for a backdrop); zeros when there is no text.
    """
    cw, ch = atlas.cell
    ox, oy = origin
    rows = []
    for r, line in enumerate(lines):
        for c, char in enumerate(line):
            if char != " ":
                rows.append((ox + c * cw, oy + r * ch, atlas.index(char)))
    glyphs = np.array(rows, dtype=np.float32).reshape(-1, 3)
    longest = max((len(line) for line in lines), default=0)
    if longest == 0:
        return glyphs, (0, 0, 0, 0)
    margin = max(2, ch // 4)
    panel = (ox - margin, oy - margin, longest * cw + 2 * margin, len(lines) * ch + 2 * margin)
    return glyphs, panel
