"""The HUD's glyph atlas and text layout."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.errors import InputError
from fvvgraph.player.hud import GlyphAtlas, glyph_atlas, layout_text


def _cell(atlas: GlyphAtlas, char: str) -> np.ndarray:
    k = atlas.index(char)
    w, h = atlas.cell
    r, c = divmod(k, atlas.columns)
    return atlas.image[r * h:(r + 1) * h, c * w:(c + 1) * w]


@pytest.mark.parametrize("size", [10, 16, 24], ids=["10px", "16px", "24px"])
def test_atlas_has_a_glyph_for_each_printable_character(size: int) -> None:
    atlas = glyph_atlas(size)
    w, h = atlas.cell
    assert h >= size and w >= size // 2
    assert _cell(atlas, " ").max() == 0
    for char in "Aa0.:|>":
        assert _cell(atlas, char).max() > 64, char
    assert (_cell(atlas, "M") != _cell(atlas, "W")).any()
    assert glyph_atlas(size) is atlas  # rasterised once


def test_characters_outside_ascii_fall_back_to_a_question_mark() -> None:
    atlas = glyph_atlas(12)
    assert atlas.index("é") == atlas.index("?")


def test_layout_places_cells_on_a_grid_and_skips_spaces() -> None:
    atlas = glyph_atlas(12)
    w, h = atlas.cell
    glyphs, panel = layout_text(["ab c", "d"], atlas, origin=(10, 20))
    assert glyphs.tolist() == [
        [10, 20, atlas.index("a")], [10 + w, 20, atlas.index("b")],
        [10 + 3 * w, 20, atlas.index("c")], [10, 20 + h, atlas.index("d")]]
    x, y, pw, ph = panel
    assert x < 10 and y < 20 and x + pw > 10 + 4 * w and y + ph > 20 + 2 * h
    assert layout_text([], atlas)[1] == (0, 0, 0, 0)


def test_absurd_font_sizes_are_refused() -> None:
    with pytest.raises(InputError, match=r"6\.\.128"):
        glyph_atlas(2)
